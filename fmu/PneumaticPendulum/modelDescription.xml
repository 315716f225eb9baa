<?xml version="1.0" encoding="UTF-8"?>
<!-- Keep in step with the ValueReference enum of config.h (tests/fmu/test_fmu.py checks it); the guid is written only here (CMake generates fmu_guid.h from it). -->
<fmiModelDescription fmiVersion="2.0" modelName="PneumaticPendulum"
  guid="{6f3c9a52-2b1e-4c61-9d0e-5e7a1c4b8f21}"
  description="Pneumatically driven inverted pendulum (Wiboonjaroen and Sujitjorn; Zilic, Pavkovic and Zorc 2009): slider with uniform rod, Stribeck friction with stick-slip, end stops; actuator 0: the paper's second-order force model with lead and force limit, actuator 1: two polytropic chambers behind a proportional 5/3 valve (ISO 6358 flows)"
  generationTool="pendhil fmu/ (hand-written C)" version="0.1.0" variableNamingConvention="structured" numberOfEventIndicators="4">
  <ModelExchange modelIdentifier="PneumaticPendulum" canGetAndSetFMUstate="true" canSerializeFMUstate="true" completedIntegratorStepNotNeeded="true">
    <SourceFiles><File name="model.c"/><File name="check.c"/><File name="solver.c"/><File name="variables.c"/><File name="fmi2.c"/><File name="fmi2_modes.c"/><File name="fmi2_state.c"/></SourceFiles>
  </ModelExchange>
  <CoSimulation modelIdentifier="PneumaticPendulum" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true">
    <SourceFiles><File name="model.c"/><File name="check.c"/><File name="solver.c"/><File name="variables.c"/><File name="fmi2.c"/><File name="fmi2_modes.c"/><File name="fmi2_state.c"/></SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="rad/s2"><BaseUnit rad="1" s="-2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N/s"><BaseUnit kg="1" m="1" s="-3"/></Unit>
    <Unit name="N/s2"><BaseUnit kg="1" m="1" s="-4"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="Pa"><BaseUnit kg="1" m="-1" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="Pa/s"><BaseUnit kg="1" m="-1" s="-3"/></Unit>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="1/s2"><BaseUnit s="-2"/></Unit>
    <Unit name="K"><BaseUnit K="1"/></Unit>
    <Unit name="m3/(s.Pa)"><BaseUnit kg="-1" m="4" s="1"/></Unit>
    <Unit name="m2"><BaseUnit m="2"/></Unit>
    <Unit name="m3"><BaseUnit m="3"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="N/V"><BaseUnit m="-1" s="1" A="1"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="N.kg.s/V"><BaseUnit kg="1" m="-1" s="2" A="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors: bad parameters, bad inputs, wrong calling sequence"/>
    <Category name="logStatusWarning" description="warnings: an input beyond its documented bound, clamped to it"/>
    <Category name="logEvents" description="mode switches: stick, slip, end stops, force limit"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.001"/>
  <VendorAnnotations>
    <!-- read by fmu/fmi3/description.py: the states the FMU resets at events get reinit="true" in FMI 3.0 -->
    <Tool name="pendhil"><fmi3 reinit="x x_dot theta_dot F F_dot coupling_slip_velocity"/></Tool>
  </VendorAnnotations>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact" description="slider position (0 = mid-stroke); its start value is the initial state"><Real unit="m" start="0" nominal="0.25"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="x_dot" valueReference="1" causality="output" variability="continuous" initial="exact" description="slider velocity; its start value is the initial state"><Real unit="m/s" start="0" nominal="0.5"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="theta" valueReference="2" causality="output" variability="continuous" initial="exact" description="pendulum angle from the upright, positive towards +x; its start value is the initial state"><Real unit="rad" start="0" nominal="0.1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="theta_dot" valueReference="3" causality="output" variability="continuous" initial="exact" description="pendulum angular velocity; its start value is the initial state"><Real unit="rad/s" start="0" nominal="1"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="F" valueReference="4" causality="output" variability="continuous" initial="exact" description="paper actuator: force of the third-order force model (model state x5; held with actuator = 1); its start value is the initial state"><Real unit="N" start="0" nominal="100"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="F_dot" valueReference="5" causality="output" variability="continuous" initial="exact" description="paper actuator: rate of F (model state x6; held with actuator = 1); its start value is the initial state"><Real unit="N/s" start="0" nominal="1000"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="der(x)" valueReference="6" causality="local" variability="continuous" initial="calculated" description="time derivative of x"><Real unit="m/s" derivative="1"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="der(x_dot)" valueReference="7" causality="local" variability="continuous" initial="calculated" description="time derivative of x_dot"><Real unit="m/s2" derivative="2"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="der(theta)" valueReference="8" causality="local" variability="continuous" initial="calculated" description="time derivative of theta"><Real unit="rad/s" derivative="3"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="der(theta_dot)" valueReference="9" causality="local" variability="continuous" initial="calculated" description="time derivative of theta_dot"><Real unit="rad/s2" derivative="4"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="der(F)" valueReference="10" causality="local" variability="continuous" initial="calculated" description="time derivative of F"><Real unit="N/s" derivative="5"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="der(F_dot)" valueReference="11" causality="local" variability="continuous" initial="calculated" description="time derivative of F_dot"><Real unit="N/s2" derivative="6"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="u" valueReference="12" causality="input" variability="continuous" description="valve command relative to the valve neutral, limited to +-u_max"><Real unit="V" start="0"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="F_dist" valueReference="13" causality="input" variability="continuous" description="disturbance force on the slider (+x)"><Real unit="N" start="0"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="tau_dist" valueReference="14" causality="input" variability="continuous" description="disturbance torque on the pendulum (positive increases theta)"><Real unit="N.m" start="0"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="p_A" valueReference="15" causality="output" variability="continuous" initial="calculated" description="absolute pressure of chamber A (pushes +x): actuator 1 the chamber state, actuator 0 (p_s + p_0)/2 + F_a/(2 A_p), so that A_p (p_A - p_B) = F_a"><Real unit="Pa"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="p_B" valueReference="16" causality="output" variability="continuous" initial="calculated" description="absolute pressure of chamber B (pushes -x): actuator 1 the chamber state, actuator 0 (p_s + p_0)/2 - F_a/(2 A_p)"><Real unit="Pa"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="F_fr" valueReference="17" causality="output" variability="continuous" initial="calculated" description="friction force on the slider (opposes +x motion)"><Real unit="N"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="m_s" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="slider + piston mass"><Real unit="kg" start="0.91"/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="m_p" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="pendulum (uniform rod) mass"><Real unit="kg" start="0.06"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="L" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="pendulum half-length (total length 2L)"><Real unit="m" start="0.2"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="A_p" valueReference="23" causality="parameter" variability="fixed" initial="exact" description="piston cross-section"><Real unit="m2" start="1.8e-4"/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="V_0" valueReference="24" causality="parameter" variability="fixed" initial="exact" description="total air volume (documentary: the force model's K_0, Omega_0, zeta, T_D already contain it)"><Real unit="m3" start="9e-5"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="p_s" valueReference="25" causality="parameter" variability="fixed" initial="exact" description="air supply pressure (10 bar)"><Real unit="Pa" start="1e6"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="p_0" valueReference="26" causality="parameter" variability="fixed" initial="exact" description="atmospheric pressure (1 bar)"><Real unit="Pa" start="1e5"/></ScalarVariable>
    <!-- 26 --><ScalarVariable name="K_v" valueReference="27" causality="parameter" variability="fixed" initial="exact" description="proportional valve gain parameter (documentary, printed K_p in the paper)"><Real unit="N.kg.s/V" start="3.9e-6"/></ScalarVariable>
    <!-- 27 --><ScalarVariable name="K_0" valueReference="28" causality="parameter" variability="fixed" initial="exact" description="applied force model gain"><Real unit="N/V" start="62.1"/></ScalarVariable>
    <!-- 28 --><ScalarVariable name="Omega_0" valueReference="29" causality="parameter" variability="fixed" initial="exact" description="applied force model natural frequency"><Real unit="rad/s" start="28"/></ScalarVariable>
    <!-- 29 --><ScalarVariable name="zeta" valueReference="30" causality="parameter" variability="fixed" initial="exact" description="applied force model damping ratio"><Real start="0.68"/></ScalarVariable>
    <!-- 30 --><ScalarVariable name="T_D" valueReference="31" causality="parameter" variability="fixed" initial="exact" description="applied force model lead time constant"><Real unit="s" start="0.037"/></ScalarVariable>
    <!-- 31 --><ScalarVariable name="F_s" valueReference="32" causality="parameter" variability="fixed" initial="exact" description="breakaway (static) friction"><Real unit="N" start="31.2"/></ScalarVariable>
    <!-- 32 --><ScalarVariable name="F_c" valueReference="33" causality="parameter" variability="fixed" initial="exact" description="Coulomb friction"><Real unit="N" start="14.5"/></ScalarVariable>
    <!-- 33 --><ScalarVariable name="b" valueReference="34" causality="parameter" variability="fixed" initial="exact" description="viscous friction coefficient"><Real unit="N.s/m" start="26"/></ScalarVariable>
    <!-- 34 --><ScalarVariable name="delta" valueReference="35" causality="parameter" variability="fixed" initial="exact" description="Stribeck exponent"><Real start="1"/></ScalarVariable>
    <!-- 35 --><ScalarVariable name="v_s" valueReference="36" causality="parameter" variability="fixed" initial="exact" description="Stribeck speed"><Real unit="m/s" start="0.02"/></ScalarVariable>
    <!-- 36 --><ScalarVariable name="g" valueReference="37" causality="parameter" variability="fixed" initial="exact" description="gravitational acceleration"><Real unit="m/s2" start="9.81"/></ScalarVariable>
    <!-- 37 --><ScalarVariable name="stroke" valueReference="38" causality="parameter" variability="fixed" initial="exact" description="half-stroke: end stops at +-stroke"><Real unit="m" start="0.25"/></ScalarVariable>
    <!-- 38 --><ScalarVariable name="u_max" valueReference="39" causality="parameter" variability="fixed" initial="exact" description="valve range about its neutral: |u| not above u_max"><Real unit="V" start="5"/></ScalarVariable>
    <!-- 39 --><ScalarVariable name="cs_tolerance" valueReference="40" causality="parameter" variability="fixed" initial="exact" description="relative tolerance of the co-simulation solver (Dormand-Prince 5(4) with event location)"><Real start="1e-8"/></ScalarVariable>
    <!-- 40 --><ScalarVariable name="x_start" valueReference="41" causality="parameter" variability="fixed" initial="exact" description="initial value of x (the same value as the start value of x: setting either sets both; for masters that set only parameters)"><Real unit="m" start="0"/></ScalarVariable>
    <!-- 41 --><ScalarVariable name="x_dot_start" valueReference="42" causality="parameter" variability="fixed" initial="exact" description="initial value of x_dot (the same value as the start value of x_dot: setting either sets both; for masters that set only parameters)"><Real unit="m/s" start="0"/></ScalarVariable>
    <!-- 42 --><ScalarVariable name="theta_start" valueReference="43" causality="parameter" variability="fixed" initial="exact" description="initial value of theta (the same value as the start value of theta: setting either sets both; for masters that set only parameters)"><Real unit="rad" start="0"/></ScalarVariable>
    <!-- 43 --><ScalarVariable name="theta_dot_start" valueReference="44" causality="parameter" variability="fixed" initial="exact" description="initial value of theta_dot (the same value as the start value of theta_dot: setting either sets both; for masters that set only parameters)"><Real unit="rad/s" start="0"/></ScalarVariable>
    <!-- 44 --><ScalarVariable name="F_start" valueReference="45" causality="parameter" variability="fixed" initial="exact" description="initial value of F (the same value as the start value of F: setting either sets both; for masters that set only parameters)"><Real unit="N" start="0"/></ScalarVariable>
    <!-- 45 --><ScalarVariable name="F_dot_start" valueReference="46" causality="parameter" variability="fixed" initial="exact" description="initial value of F_dot (the same value as the start value of F_dot: setting either sets both; for masters that set only parameters)"><Real unit="N/s" start="0"/></ScalarVariable>
    <!-- 46 --><ScalarVariable name="friction" valueReference="50" causality="parameter" variability="fixed" initial="exact" description="friction model: 0 off, 1 viscous (b x_dot), 2 stribeck (with stick-slip) = index into FRICTION_MODELS"><Integer min="0" max="2" start="2"/></ScalarVariable>
    <!-- 47 --><ScalarVariable name="td_coupling" valueReference="51" causality="parameter" variability="fixed" initial="exact" description="where F + T_D F_dot acts: 0 cart equation only (paper), 1 cart and pendulum (consistent) = index into TD_COUPLINGS"><Integer min="0" max="1" start="0"/></ScalarVariable>
    <!-- 48 --><ScalarVariable name="stuck" valueReference="52" causality="local" variability="discrete" initial="calculated" description="1 while the slider is at rest (static friction or end stop)"><Integer /></ScalarVariable>
    <!-- 49 --><ScalarVariable name="end_stop" valueReference="53" causality="local" variability="discrete" initial="calculated" description="+1 / -1 while resting against the end stop at +stroke / -stroke, else 0"><Integer /></ScalarVariable>
    <!-- 50 --><ScalarVariable name="force_limited" valueReference="54" causality="local" variability="discrete" initial="calculated" description="+1 / -1 while the force is held at +-A_p (p_s - p_0), else 0"><Integer /></ScalarVariable>
    <!-- 51 --><ScalarVariable name="p_chamber_A" valueReference="60" causality="local" variability="continuous" initial="calculated" description="pneumatic actuator: absolute pressure of chamber A (state; starts at p_A_start, or the valve-at-null pressure if that is 0; held with actuator = 0)"><Real unit="Pa" nominal="1e5"/></ScalarVariable>
    <!-- 52 --><ScalarVariable name="p_chamber_B" valueReference="61" causality="local" variability="continuous" initial="calculated" description="pneumatic actuator: absolute pressure of chamber B (state; starts at p_B_start, or the valve-at-null pressure if that is 0; held with actuator = 0)"><Real unit="Pa" nominal="1e5"/></ScalarVariable>
    <!-- 53 --><ScalarVariable name="spool" valueReference="62" causality="local" variability="continuous" initial="calculated" description="pneumatic actuator: valve spool position, normalised (|spool| = 1 fully open, > 0 opens P-A and B-E; state, starts at rest at 0)"><Real nominal="1"/></ScalarVariable>
    <!-- 54 --><ScalarVariable name="spool_dot" valueReference="63" causality="local" variability="continuous" initial="calculated" description="pneumatic actuator: spool velocity (state, starts at 0)"><Real unit="1/s" nominal="100"/></ScalarVariable>
    <!-- 55 --><ScalarVariable name="der(p_chamber_A)" valueReference="64" causality="local" variability="continuous" initial="calculated" description="time derivative of p_chamber_A"><Real unit="Pa/s" derivative="51"/></ScalarVariable>
    <!-- 56 --><ScalarVariable name="der(p_chamber_B)" valueReference="65" causality="local" variability="continuous" initial="calculated" description="time derivative of p_chamber_B"><Real unit="Pa/s" derivative="52"/></ScalarVariable>
    <!-- 57 --><ScalarVariable name="der(spool)" valueReference="66" causality="local" variability="continuous" initial="calculated" description="time derivative of spool"><Real unit="1/s" derivative="53"/></ScalarVariable>
    <!-- 58 --><ScalarVariable name="der(spool_dot)" valueReference="67" causality="local" variability="continuous" initial="calculated" description="time derivative of spool_dot"><Real unit="1/s2" derivative="54"/></ScalarVariable>
    <!-- 59 --><ScalarVariable name="F_a" valueReference="70" causality="output" variability="continuous" initial="calculated" description="force of the cylinder on the slider: actuator 0 sat(F + T_D F_dot, +-A_p (p_s - p_0)), actuator 1 A_p (p_A - p_B)"><Real unit="N"/></ScalarVariable>
    <!-- 60 --><ScalarVariable name="V_dead" valueReference="80" causality="parameter" variability="fixed" initial="exact" description="pneumatic: dead volume of each chamber (ports, fittings, tubing), &gt; 0"><Real unit="m3" start="5e-6"/></ScalarVariable>
    <!-- 61 --><ScalarVariable name="T_s" valueReference="81" causality="parameter" variability="fixed" initial="exact" description="pneumatic: supply air temperature (also the upstream temperature of every edge), &gt; 0"><Real unit="K" start="293.15"/></ScalarVariable>
    <!-- 62 --><ScalarVariable name="C_valve" valueReference="82" causality="parameter" variability="fixed" initial="exact" description="pneumatic: ISO 6358 sonic conductance of one fully open metering edge, &gt; 0"><Real unit="m3/(s.Pa)" start="2.75e-8"/></ScalarVariable>
    <!-- 63 --><ScalarVariable name="b_cr" valueReference="83" causality="parameter" variability="fixed" initial="exact" description="pneumatic: ISO 6358 critical pressure ratio, in (0, 1)"><Real start="0.3"/></ScalarVariable>
    <!-- 64 --><ScalarVariable name="r_lam" valueReference="84" causality="parameter" variability="fixed" initial="exact" description="pneumatic: pressure ratio above which the flow is linear in the pressure drop (laminar tail), in (b_cr, 1)"><Real start="0.995"/></ScalarVariable>
    <!-- 65 --><ScalarVariable name="leak" valueReference="85" causality="parameter" variability="fixed" initial="exact" description="pneumatic: leakage conductance of every metering edge as a fraction of C_valve, &gt;= 0"><Real start="0.002"/></ScalarVariable>
    <!-- 66 --><ScalarVariable name="omega_v" valueReference="86" causality="parameter" variability="fixed" initial="exact" description="pneumatic: natural frequency of the valve spool, &gt; 0"><Real unit="rad/s" start="628.3185307179586"/></ScalarVariable>
    <!-- 67 --><ScalarVariable name="zeta_v" valueReference="87" causality="parameter" variability="fixed" initial="exact" description="pneumatic: damping ratio of the valve spool, &gt; 0"><Real start="0.7"/></ScalarVariable>
    <!-- 68 --><ScalarVariable name="n_poly" valueReference="88" causality="parameter" variability="fixed" initial="exact" description="pneumatic: polytropic exponent of the chambers, in [1, 1.4]"><Real start="1.2"/></ScalarVariable>
    <!-- 69 --><ScalarVariable name="p_A_start" valueReference="89" causality="parameter" variability="fixed" initial="exact" description="pneumatic: initial absolute pressure of chamber A; 0 = the valve-at-null equilibrium pressure"><Real unit="Pa" start="0"/></ScalarVariable>
    <!-- 70 --><ScalarVariable name="p_B_start" valueReference="90" causality="parameter" variability="fixed" initial="exact" description="pneumatic: initial absolute pressure of chamber B; 0 = the valve-at-null equilibrium pressure"><Real unit="Pa" start="0"/></ScalarVariable>
    <!-- 71 --><ScalarVariable name="actuator" valueReference="100" causality="parameter" variability="fixed" initial="exact" description="actuator model: 0 paper (third-order force model, eq. 22), 1 pneumatic (chambers and valve, docs/pneumatic-model.md)"><Integer min="0" max="1" start="0"/></ScalarVariable>
    <!-- 72 --><ScalarVariable name="cs_solver" valueReference="101" causality="parameter" variability="fixed" initial="exact" description="co-simulation solver: 0 Dormand-Prince 5(4), 1 Rosenbrock 4(3) with a finite-difference Jacobian (for stiff chambers: small dead volumes, wide-open edges), 2 automatic (Dormand-Prince, switching to Rosenbrock per communication step while the chambers are stiff and back); all with event location"><Integer min="0" max="2" start="0"/></ScalarVariable>
    <!-- 73 --><ScalarVariable name="coupling_offset" valueReference="110" causality="local" variability="continuous" initial="calculated" description="magnetic coupling: the piston's position minus the slider's, x_piston - x (state; starts at 0, changes only while the coupling slips; the chambers see x + coupling_offset)"><Real unit="m" nominal="1e-3"/></ScalarVariable>
    <!-- 74 --><ScalarVariable name="coupling_slip_velocity" valueReference="111" causality="local" variability="continuous" initial="calculated" description="magnetic coupling: the piston's velocity minus the slider's (state; 0 while the coupling holds)"><Real unit="m/s" nominal="0.1"/></ScalarVariable>
    <!-- 75 --><ScalarVariable name="der(coupling_offset)" valueReference="112" causality="local" variability="continuous" initial="calculated" description="time derivative of coupling_offset"><Real unit="m/s" derivative="73"/></ScalarVariable>
    <!-- 76 --><ScalarVariable name="der(coupling_slip_velocity)" valueReference="113" causality="local" variability="continuous" initial="calculated" description="time derivative of coupling_slip_velocity"><Real unit="m/s2" derivative="74"/></ScalarVariable>
    <!-- 77 --><ScalarVariable name="F_coupling" valueReference="114" causality="local" variability="continuous" initial="calculated" description="force the magnetic coupling transmits from the piston to the slider: F_a - m_piston x_ddot while it holds (F_a if F_hold = 0), +-F_hold while it slips"><Real unit="N"/></ScalarVariable>
    <!-- 78 --><ScalarVariable name="F_hold" valueReference="91" causality="parameter" variability="fixed" initial="exact" description="magnetic coupling of a rodless cylinder: holding force, &gt;= 0; 0 = rigid (no decoupling)"><Real unit="N" start="0"/></ScalarVariable>
    <!-- 79 --><ScalarVariable name="m_piston" valueReference="92" causality="parameter" variability="fixed" initial="exact" description="magnetic coupling: mass of the piston (with its magnets), part of m_s; &gt; 0 and &lt; m_s when F_hold &gt; 0"><Real unit="kg" start="0.05"/></ScalarVariable>
    <!-- 80 --><ScalarVariable name="decoupled" valueReference="102" causality="local" variability="discrete" initial="calculated" description="+1 / -1 while the magnetic coupling slips with the piston moving faster / slower than the slider, else 0"><Integer /></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="59"/>
    </Outputs>
    <Derivatives>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="75"/>
      <Unknown index="76"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="73"/>
      <Unknown index="74"/>
      <Unknown index="75"/>
      <Unknown index="76"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
