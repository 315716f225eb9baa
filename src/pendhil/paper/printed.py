"""Every number the paper prints, as printed (strings keep the printed precision).

Source: Wiboonjaroen & Sujitjorn, "Stabilization of an Inverted Pendulum System via
State-PI Feedback" (../shared/paper/). Minus signs normalised to ASCII.
"""

from __future__ import annotations

# ---- Example 1 (Section III) ------------------------------------------------------------
EX1_OPEN_LOOP = ("0", "-2")
EX1_POLES = ("-4.1002+3.8486j", "-4.1002-3.8486j", "-20")
EX1_CANONICAL_LAST_ROW = ("0", "-2")
EX1_DELTA_D = ("632.46", "195.63", "28.20")  # α0, α1, α2 (α3 = 1)
EX1_KP = ("-26.2", "0")
EX1_KI = ("-195.63", "-632.41")

# ---- Example 2 --------------------------------------------------------------------------
EX2_OPEN_LOOP = ("31.3050", "-31.3050", "-100")
EX2_CANONICAL_LAST_ROW = ("98000", "980", "-100")
EX2_TEXT_ADDED_POLE = "-100"
EX2_DELTA_D = ("200000", "34000", "2600", "90")  # α0 … α3 (α4 = 1)
EX2_KI = ("9820", "122.4", "-26")
EX2_KP = ("317.71", "-7.79", "-0.30")

# ---- Pendulum (Sections IV–V) -----------------------------------------------------------
#: Section V's A matrix: (row, col) 1-based → printed entry (zeros and the ones omitted).
PENDULUM_A = {
    (2, 2): "-28.1081", (2, 3): "-0.4772", (2, 5): "1.0811", (2, 6): "0.0400",
    (4, 2): "105.4054", (4, 3): "38.5772", (4, 5): "-4.0541",
    (6, 5): "-784", (6, 6): "-38.8000",
}
PENDULUM_B6 = "48686.4000"
PENDULUM_OPEN_LOOP = ("0", "-6.0249", "6.0915", "-19.0400+20.5299j", "-19.0400-20.5299j",
                      "-28.1747")
#: Last row of the canonical Ac, printed as "× 10³" (−a0 … −a5).
PENDULUM_CANONICAL_LAST_ROW = ("0", "810.6814e3", "69.6205e3", "-19.5337e3", "-1.8158e3",
                               "-0.0662e3")
PENDULUM_KP = {
    -20: ("0", "3.198", "-0.125", "-0.179", "-0.107", "0.001"),
    -50: ("0", "14.461", "0.067", "-0.326", "-0.541", "-3.726"),
}
PENDULUM_KI = {
    -20: ("0.011", "142.136", "-15.765", "-4.011", "-5.466", "-0.011"),
    -50: ("0.027", "290.897", "-36.526", "-8.814", "-11.187", "-0.021"),
}
ACKERMANN_K = ("-0.001", "6.109", "1.059", "0.154", "-0.251", "-0.001")


def printed_pendulum_matrix() -> tuple[list[list[float]], list[float]]:
    """(A, b) exactly as Section V prints them (4 decimals, with −38.8000)."""
    A = [[0.0] * 6 for _ in range(6)]
    A[0][1] = A[2][3] = A[4][5] = 1.0
    for (i, j), s in PENDULUM_A.items():
        A[i - 1][j - 1] = float(s)
    b = [0.0] * 5 + [float(PENDULUM_B6)]
    return A, b
