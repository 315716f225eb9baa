<?xml version="1.0" encoding="UTF-8"?>
<!-- generated from modelDescription.xml by fmu/fmi3/description.py: do not edit -->
<fmiModelDescription fmiVersion="3.0" modelName="PneumaticPendulum" instantiationToken="{6f3c9a52-2b1e-4c61-9d0e-5e7a1c4b8f21}" description="Pneumatically driven inverted pendulum (Wiboonjaroen and Sujitjorn; Zilic, Pavkovic and Zorc 2009): slider with uniform rod, Stribeck friction with stick-slip, end stops; actuator 0: the paper's second-order force model with lead and force limit, actuator 1: two polytropic chambers behind a proportional 5/3 valve (ISO 6358 flows)" generationTool="pendhil fmu/ (hand-written C)" version="0.1.0" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="PneumaticPendulum" canGetAndSetFMUState="true" canSerializeFMUState="true" needsCompletedIntegratorStep="false" />
  <CoSimulation modelIdentifier="PneumaticPendulum" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="false" />
  <UnitDefinitions>
    <Unit name="m">
      <BaseUnit m="1" />
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1" />
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2" />
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1" />
    </Unit>
    <Unit name="rad/s">
      <BaseUnit rad="1" s="-1" />
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit rad="1" s="-2" />
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2" />
    </Unit>
    <Unit name="N/s">
      <BaseUnit kg="1" m="1" s="-3" />
    </Unit>
    <Unit name="N/s2">
      <BaseUnit kg="1" m="1" s="-4" />
    </Unit>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1" />
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2" />
    </Unit>
    <Unit name="Pa">
      <BaseUnit kg="1" m="-1" s="-2" />
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1" />
    </Unit>
    <Unit name="Pa/s">
      <BaseUnit kg="1" m="-1" s="-3" />
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1" />
    </Unit>
    <Unit name="1/s2">
      <BaseUnit s="-2" />
    </Unit>
    <Unit name="K">
      <BaseUnit K="1" />
    </Unit>
    <Unit name="m3/(s.Pa)">
      <BaseUnit kg="-1" m="4" s="1" />
    </Unit>
    <Unit name="m2">
      <BaseUnit m="2" />
    </Unit>
    <Unit name="m3">
      <BaseUnit m="3" />
    </Unit>
    <Unit name="s">
      <BaseUnit s="1" />
    </Unit>
    <Unit name="N/V">
      <BaseUnit m="-1" s="1" A="1" />
    </Unit>
    <Unit name="N.s/m">
      <BaseUnit kg="1" s="-1" />
    </Unit>
    <Unit name="N.kg.s/V">
      <BaseUnit kg="1" m="-1" s="2" A="1" />
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors: bad parameters, bad inputs, wrong calling sequence" />
    <Category name="logStatusWarning" description="warnings: an input beyond its documented bound, clamped to it" />
    <Category name="logEvents" description="mode switches: stick, slip, end stops, force limit" />
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.001" />
  <ModelVariables>
    <Float64 name="time" valueReference="1000000" causality="independent" variability="continuous" unit="s" description="simulation time" />
    <Float64 name="x" valueReference="0" causality="output" variability="continuous" initial="exact" description="slider position (0 = mid-stroke); its start value is the initial state" unit="m" start="0" nominal="0.25" reinit="true" />
    <Float64 name="x_dot" valueReference="1" causality="output" variability="continuous" initial="exact" description="slider velocity; its start value is the initial state" unit="m/s" start="0" nominal="0.5" reinit="true" />
    <Float64 name="theta" valueReference="2" causality="output" variability="continuous" initial="exact" description="pendulum angle from the upright, positive towards +x; its start value is the initial state" unit="rad" start="0" nominal="0.1" />
    <Float64 name="theta_dot" valueReference="3" causality="output" variability="continuous" initial="exact" description="pendulum angular velocity; its start value is the initial state" unit="rad/s" start="0" nominal="1" reinit="true" />
    <Float64 name="F" valueReference="4" causality="output" variability="continuous" initial="exact" description="paper actuator: force of the third-order force model (model state x5; held with actuator = 1); its start value is the initial state" unit="N" start="0" nominal="100" reinit="true" />
    <Float64 name="F_dot" valueReference="5" causality="output" variability="continuous" initial="exact" description="paper actuator: rate of F (model state x6; held with actuator = 1); its start value is the initial state" unit="N/s" start="0" nominal="1000" reinit="true" />
    <Float64 name="der(x)" valueReference="6" causality="local" variability="continuous" initial="calculated" description="time derivative of x" unit="m/s" derivative="0" />
    <Float64 name="der(x_dot)" valueReference="7" causality="local" variability="continuous" initial="calculated" description="time derivative of x_dot" unit="m/s2" derivative="1" />
    <Float64 name="der(theta)" valueReference="8" causality="local" variability="continuous" initial="calculated" description="time derivative of theta" unit="rad/s" derivative="2" />
    <Float64 name="der(theta_dot)" valueReference="9" causality="local" variability="continuous" initial="calculated" description="time derivative of theta_dot" unit="rad/s2" derivative="3" />
    <Float64 name="der(F)" valueReference="10" causality="local" variability="continuous" initial="calculated" description="time derivative of F" unit="N/s" derivative="4" />
    <Float64 name="der(F_dot)" valueReference="11" causality="local" variability="continuous" initial="calculated" description="time derivative of F_dot" unit="N/s2" derivative="5" />
    <Float64 name="u" valueReference="12" causality="input" variability="continuous" description="valve command relative to the valve neutral, limited to +-u_max" unit="V" start="0" />
    <Float64 name="F_dist" valueReference="13" causality="input" variability="continuous" description="disturbance force on the slider (+x)" unit="N" start="0" />
    <Float64 name="tau_dist" valueReference="14" causality="input" variability="continuous" description="disturbance torque on the pendulum (positive increases theta)" unit="N.m" start="0" />
    <Float64 name="p_A" valueReference="15" causality="output" variability="continuous" initial="calculated" description="absolute pressure of chamber A (pushes +x): actuator 1 the chamber state, actuator 0 (p_s + p_0)/2 + F_a/(2 A_p), so that A_p (p_A - p_B) = F_a" unit="Pa" />
    <Float64 name="p_B" valueReference="16" causality="output" variability="continuous" initial="calculated" description="absolute pressure of chamber B (pushes -x): actuator 1 the chamber state, actuator 0 (p_s + p_0)/2 - F_a/(2 A_p)" unit="Pa" />
    <Float64 name="F_fr" valueReference="17" causality="output" variability="continuous" initial="calculated" description="friction force on the slider (opposes +x motion)" unit="N" />
    <Float64 name="m_s" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="slider + piston mass" unit="kg" start="0.91" />
    <Float64 name="m_p" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="pendulum (uniform rod) mass" unit="kg" start="0.06" />
    <Float64 name="L" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="pendulum half-length (total length 2L)" unit="m" start="0.2" />
    <Float64 name="A_p" valueReference="23" causality="parameter" variability="fixed" initial="exact" description="piston cross-section" unit="m2" start="1.8e-4" />
    <Float64 name="V_0" valueReference="24" causality="parameter" variability="fixed" initial="exact" description="total air volume (documentary: the force model's K_0, Omega_0, zeta, T_D already contain it)" unit="m3" start="9e-5" />
    <Float64 name="p_s" valueReference="25" causality="parameter" variability="fixed" initial="exact" description="air supply pressure (10 bar)" unit="Pa" start="1e6" />
    <Float64 name="p_0" valueReference="26" causality="parameter" variability="fixed" initial="exact" description="atmospheric pressure (1 bar)" unit="Pa" start="1e5" />
    <Float64 name="K_v" valueReference="27" causality="parameter" variability="fixed" initial="exact" description="proportional valve gain parameter (documentary, printed K_p in the paper)" unit="N.kg.s/V" start="3.9e-6" />
    <Float64 name="K_0" valueReference="28" causality="parameter" variability="fixed" initial="exact" description="applied force model gain" unit="N/V" start="62.1" />
    <Float64 name="Omega_0" valueReference="29" causality="parameter" variability="fixed" initial="exact" description="applied force model natural frequency" unit="rad/s" start="28" />
    <Float64 name="zeta" valueReference="30" causality="parameter" variability="fixed" initial="exact" description="applied force model damping ratio" start="0.68" />
    <Float64 name="T_D" valueReference="31" causality="parameter" variability="fixed" initial="exact" description="applied force model lead time constant" unit="s" start="0.037" />
    <Float64 name="F_s" valueReference="32" causality="parameter" variability="fixed" initial="exact" description="breakaway (static) friction" unit="N" start="31.2" />
    <Float64 name="F_c" valueReference="33" causality="parameter" variability="fixed" initial="exact" description="Coulomb friction" unit="N" start="14.5" />
    <Float64 name="b" valueReference="34" causality="parameter" variability="fixed" initial="exact" description="viscous friction coefficient" unit="N.s/m" start="26" />
    <Float64 name="delta" valueReference="35" causality="parameter" variability="fixed" initial="exact" description="Stribeck exponent" start="1" />
    <Float64 name="v_s" valueReference="36" causality="parameter" variability="fixed" initial="exact" description="Stribeck speed" unit="m/s" start="0.02" />
    <Float64 name="g" valueReference="37" causality="parameter" variability="fixed" initial="exact" description="gravitational acceleration" unit="m/s2" start="9.81" />
    <Float64 name="stroke" valueReference="38" causality="parameter" variability="fixed" initial="exact" description="half-stroke: end stops at +-stroke" unit="m" start="0.25" />
    <Float64 name="u_max" valueReference="39" causality="parameter" variability="fixed" initial="exact" description="valve range about its neutral: |u| not above u_max" unit="V" start="5" />
    <Float64 name="cs_tolerance" valueReference="40" causality="parameter" variability="fixed" initial="exact" description="relative tolerance of the co-simulation solver (Dormand-Prince 5(4) with event location)" start="1e-8" />
    <Float64 name="x_start" valueReference="41" causality="parameter" variability="fixed" initial="exact" description="initial value of x (the same value as the start value of x: setting either sets both; for masters that set only parameters)" unit="m" start="0" />
    <Float64 name="x_dot_start" valueReference="42" causality="parameter" variability="fixed" initial="exact" description="initial value of x_dot (the same value as the start value of x_dot: setting either sets both; for masters that set only parameters)" unit="m/s" start="0" />
    <Float64 name="theta_start" valueReference="43" causality="parameter" variability="fixed" initial="exact" description="initial value of theta (the same value as the start value of theta: setting either sets both; for masters that set only parameters)" unit="rad" start="0" />
    <Float64 name="theta_dot_start" valueReference="44" causality="parameter" variability="fixed" initial="exact" description="initial value of theta_dot (the same value as the start value of theta_dot: setting either sets both; for masters that set only parameters)" unit="rad/s" start="0" />
    <Float64 name="F_start" valueReference="45" causality="parameter" variability="fixed" initial="exact" description="initial value of F (the same value as the start value of F: setting either sets both; for masters that set only parameters)" unit="N" start="0" />
    <Float64 name="F_dot_start" valueReference="46" causality="parameter" variability="fixed" initial="exact" description="initial value of F_dot (the same value as the start value of F_dot: setting either sets both; for masters that set only parameters)" unit="N/s" start="0" />
    <Int32 name="friction" valueReference="50" causality="parameter" variability="fixed" initial="exact" description="friction model: 0 off, 1 viscous (b x_dot), 2 stribeck (with stick-slip) = index into FRICTION_MODELS" min="0" max="2" start="2" />
    <Int32 name="td_coupling" valueReference="51" causality="parameter" variability="fixed" initial="exact" description="where F + T_D F_dot acts: 0 cart equation only (paper), 1 cart and pendulum (consistent) = index into TD_COUPLINGS" min="0" max="1" start="0" />
    <Int32 name="stuck" valueReference="52" causality="local" variability="discrete" initial="calculated" description="1 while the slider is at rest (static friction or end stop)" />
    <Int32 name="end_stop" valueReference="53" causality="local" variability="discrete" initial="calculated" description="+1 / -1 while resting against the end stop at +stroke / -stroke, else 0" />
    <Int32 name="force_limited" valueReference="54" causality="local" variability="discrete" initial="calculated" description="+1 / -1 while the force is held at +-A_p (p_s - p_0), else 0" />
    <Float64 name="p_chamber_A" valueReference="60" causality="local" variability="continuous" initial="calculated" description="pneumatic actuator: absolute pressure of chamber A (state; starts at p_A_start, or the valve-at-null pressure if that is 0; held with actuator = 0)" unit="Pa" nominal="1e5" />
    <Float64 name="p_chamber_B" valueReference="61" causality="local" variability="continuous" initial="calculated" description="pneumatic actuator: absolute pressure of chamber B (state; starts at p_B_start, or the valve-at-null pressure if that is 0; held with actuator = 0)" unit="Pa" nominal="1e5" />
    <Float64 name="spool" valueReference="62" causality="local" variability="continuous" initial="calculated" description="pneumatic actuator: valve spool position, normalised (|spool| = 1 fully open, &gt; 0 opens P-A and B-E; state, starts at rest at 0)" nominal="1" />
    <Float64 name="spool_dot" valueReference="63" causality="local" variability="continuous" initial="calculated" description="pneumatic actuator: spool velocity (state, starts at 0)" unit="1/s" nominal="100" />
    <Float64 name="der(p_chamber_A)" valueReference="64" causality="local" variability="continuous" initial="calculated" description="time derivative of p_chamber_A" unit="Pa/s" derivative="60" />
    <Float64 name="der(p_chamber_B)" valueReference="65" causality="local" variability="continuous" initial="calculated" description="time derivative of p_chamber_B" unit="Pa/s" derivative="61" />
    <Float64 name="der(spool)" valueReference="66" causality="local" variability="continuous" initial="calculated" description="time derivative of spool" unit="1/s" derivative="62" />
    <Float64 name="der(spool_dot)" valueReference="67" causality="local" variability="continuous" initial="calculated" description="time derivative of spool_dot" unit="1/s2" derivative="63" />
    <Float64 name="F_a" valueReference="70" causality="output" variability="continuous" initial="calculated" description="force of the cylinder on the slider: actuator 0 sat(F + T_D F_dot, +-A_p (p_s - p_0)), actuator 1 A_p (p_A - p_B)" unit="N" />
    <Float64 name="V_dead" valueReference="80" causality="parameter" variability="fixed" initial="exact" description="pneumatic: dead volume of each chamber (ports, fittings, tubing), &gt; 0" unit="m3" start="5e-6" />
    <Float64 name="T_s" valueReference="81" causality="parameter" variability="fixed" initial="exact" description="pneumatic: supply air temperature (also the upstream temperature of every edge), &gt; 0" unit="K" start="293.15" />
    <Float64 name="C_valve" valueReference="82" causality="parameter" variability="fixed" initial="exact" description="pneumatic: ISO 6358 sonic conductance of one fully open metering edge, &gt; 0" unit="m3/(s.Pa)" start="2.75e-8" />
    <Float64 name="b_cr" valueReference="83" causality="parameter" variability="fixed" initial="exact" description="pneumatic: ISO 6358 critical pressure ratio, in (0, 1)" start="0.3" />
    <Float64 name="r_lam" valueReference="84" causality="parameter" variability="fixed" initial="exact" description="pneumatic: pressure ratio above which the flow is linear in the pressure drop (laminar tail), in (b_cr, 1)" start="0.995" />
    <Float64 name="leak" valueReference="85" causality="parameter" variability="fixed" initial="exact" description="pneumatic: leakage conductance of every metering edge as a fraction of C_valve, &gt;= 0" start="0.002" />
    <Float64 name="omega_v" valueReference="86" causality="parameter" variability="fixed" initial="exact" description="pneumatic: natural frequency of the valve spool, &gt; 0" unit="rad/s" start="628.3185307179586" />
    <Float64 name="zeta_v" valueReference="87" causality="parameter" variability="fixed" initial="exact" description="pneumatic: damping ratio of the valve spool, &gt; 0" start="0.7" />
    <Float64 name="n_poly" valueReference="88" causality="parameter" variability="fixed" initial="exact" description="pneumatic: polytropic exponent of the chambers, in [1, 1.4]" start="1.2" />
    <Float64 name="p_A_start" valueReference="89" causality="parameter" variability="fixed" initial="exact" description="pneumatic: initial absolute pressure of chamber A; 0 = the valve-at-null equilibrium pressure" unit="Pa" start="0" />
    <Float64 name="p_B_start" valueReference="90" causality="parameter" variability="fixed" initial="exact" description="pneumatic: initial absolute pressure of chamber B; 0 = the valve-at-null equilibrium pressure" unit="Pa" start="0" />
    <Int32 name="actuator" valueReference="100" causality="parameter" variability="fixed" initial="exact" description="actuator model: 0 paper (third-order force model, eq. 22), 1 pneumatic (chambers and valve, docs/pneumatic-model.md)" min="0" max="1" start="0" />
    <Int32 name="cs_solver" valueReference="101" causality="parameter" variability="fixed" initial="exact" description="co-simulation solver: 0 Dormand-Prince 5(4), 1 Rosenbrock 4(3) with a finite-difference Jacobian (for stiff chambers: small dead volumes, wide-open edges), 2 automatic (Dormand-Prince, switching to Rosenbrock per communication step while the chambers are stiff and back); all with event location" min="0" max="2" start="0" />
    <Float64 name="coupling_offset" valueReference="110" causality="local" variability="continuous" initial="calculated" description="magnetic coupling: the piston's position minus the slider's, x_piston - x (state; starts at 0, changes only while the coupling slips; the chambers see x + coupling_offset)" unit="m" nominal="1e-3" />
    <Float64 name="coupling_slip_velocity" valueReference="111" causality="local" variability="continuous" initial="calculated" description="magnetic coupling: the piston's velocity minus the slider's (state; 0 while the coupling holds)" unit="m/s" nominal="0.1" reinit="true" />
    <Float64 name="der(coupling_offset)" valueReference="112" causality="local" variability="continuous" initial="calculated" description="time derivative of coupling_offset" unit="m/s" derivative="110" />
    <Float64 name="der(coupling_slip_velocity)" valueReference="113" causality="local" variability="continuous" initial="calculated" description="time derivative of coupling_slip_velocity" unit="m/s2" derivative="111" />
    <Float64 name="F_coupling" valueReference="114" causality="local" variability="continuous" initial="calculated" description="force the magnetic coupling transmits from the piston to the slider: F_a - m_piston x_ddot while it holds (F_a if F_hold = 0), +-F_hold while it slips" unit="N" />
    <Float64 name="F_hold" valueReference="91" causality="parameter" variability="fixed" initial="exact" description="magnetic coupling of a rodless cylinder: holding force, &gt;= 0; 0 = rigid (no decoupling)" unit="N" start="0" />
    <Float64 name="m_piston" valueReference="92" causality="parameter" variability="fixed" initial="exact" description="magnetic coupling: mass of the piston (with its magnets), part of m_s; &gt; 0 and &lt; m_s when F_hold &gt; 0" unit="kg" start="0.05" />
    <Int32 name="decoupled" valueReference="102" causality="local" variability="discrete" initial="calculated" description="+1 / -1 while the magnetic coupling slips with the piston moving faster / slower than the slider, else 0" />
    <Float64 name="event_indicator[1]" valueReference="1000001" causality="local" variability="continuous" initial="calculated" description="event indicator 1 (&gt; 0 while the current modes hold)" />
    <Float64 name="event_indicator[2]" valueReference="1000002" causality="local" variability="continuous" initial="calculated" description="event indicator 2 (&gt; 0 while the current modes hold)" />
    <Float64 name="event_indicator[3]" valueReference="1000003" causality="local" variability="continuous" initial="calculated" description="event indicator 3 (&gt; 0 while the current modes hold)" />
    <Float64 name="event_indicator[4]" valueReference="1000004" causality="local" variability="continuous" initial="calculated" description="event indicator 4 (&gt; 0 while the current modes hold)" />
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0" />
    <Output valueReference="1" />
    <Output valueReference="2" />
    <Output valueReference="3" />
    <Output valueReference="4" />
    <Output valueReference="5" />
    <Output valueReference="15" />
    <Output valueReference="16" />
    <Output valueReference="17" />
    <Output valueReference="70" />
    <ContinuousStateDerivative valueReference="6" />
    <ContinuousStateDerivative valueReference="7" />
    <ContinuousStateDerivative valueReference="8" />
    <ContinuousStateDerivative valueReference="9" />
    <ContinuousStateDerivative valueReference="10" />
    <ContinuousStateDerivative valueReference="11" />
    <ContinuousStateDerivative valueReference="64" />
    <ContinuousStateDerivative valueReference="65" />
    <ContinuousStateDerivative valueReference="66" />
    <ContinuousStateDerivative valueReference="67" />
    <ContinuousStateDerivative valueReference="112" />
    <ContinuousStateDerivative valueReference="113" />
    <InitialUnknown valueReference="6" />
    <InitialUnknown valueReference="7" />
    <InitialUnknown valueReference="8" />
    <InitialUnknown valueReference="9" />
    <InitialUnknown valueReference="10" />
    <InitialUnknown valueReference="11" />
    <InitialUnknown valueReference="15" />
    <InitialUnknown valueReference="16" />
    <InitialUnknown valueReference="17" />
    <InitialUnknown valueReference="60" />
    <InitialUnknown valueReference="61" />
    <InitialUnknown valueReference="62" />
    <InitialUnknown valueReference="63" />
    <InitialUnknown valueReference="64" />
    <InitialUnknown valueReference="65" />
    <InitialUnknown valueReference="66" />
    <InitialUnknown valueReference="67" />
    <InitialUnknown valueReference="70" />
    <InitialUnknown valueReference="110" />
    <InitialUnknown valueReference="111" />
    <InitialUnknown valueReference="112" />
    <InitialUnknown valueReference="113" />
    <EventIndicator valueReference="1000001" />
    <EventIndicator valueReference="1000002" />
    <EventIndicator valueReference="1000003" />
    <EventIndicator valueReference="1000004" />
  </ModelStructure>
</fmiModelDescription>
