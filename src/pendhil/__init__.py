"""pendhil — state-PI control of a pneumatic inverted pendulum.

Design (Wiboonjaroen & Sujitjorn, Theorem 1), FMU co-simulation, CAN hardware-in-the-loop
and MCAP session logs. Sign convention throughout: u = Kp x + KI ∫x (the paper's positive
feedback form), SI units, u in volts at the valve relative to its neutral.
"""

__version__ = "0.1.0"
