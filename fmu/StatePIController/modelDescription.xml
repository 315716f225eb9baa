<?xml version="1.0" encoding="UTF-8"?>
<!-- Keep in step with the ValueReference enum of config.h (tests/test_controller_fmu.py checks it); the guid is written only here (CMake generates fmu_guid.h from it). `pendhil export controller` rewrites the start values and the description with the design. -->
<fmiModelDescription fmiVersion="2.0" modelName="StatePIController"
  guid="{4c718d50-367f-4daf-8212-8a9772e88f44}"
  description="Discrete state-PI controller of pendhil (pendhil.control.StatePI): u = Kp x + w, w += Ts KI x, output limits, rate limit, anti-windup, fault hold. Template gains 0: export a designed controller with `pendhil export controller`."
  generationTool="pendhil fmu/ (hand-written C)" version="0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="StatePIController" canHandleVariableCommunicationStepSize="false" canGetAndSetFMUstate="true" canSerializeFMUstate="true">
    <SourceFiles><File name="model.c"/><File name="fmi2.c"/><File name="fmi2_modes.c"/></SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N/s"><BaseUnit kg="1" m="1" s="-3"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="V/s"><BaseUnit kg="1" m="2" s="-4" A="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="V/m"><BaseUnit kg="1" m="1" s="-3" A="-1"/></Unit>
    <Unit name="V.s/m"><BaseUnit kg="1" m="1" s="-2" A="-1"/></Unit>
    <Unit name="V/rad"><BaseUnit kg="1" m="2" s="-3" A="-1" rad="-1"/></Unit>
    <Unit name="V.s/rad"><BaseUnit kg="1" m="2" s="-2" A="-1" rad="-1"/></Unit>
    <Unit name="V/N"><BaseUnit m="1" s="-1" A="-1"/></Unit>
    <Unit name="V.s/N"><BaseUnit m="1" A="-1"/></Unit>
    <Unit name="V/(m.s)"><BaseUnit kg="1" m="1" s="-4" A="-1"/></Unit>
    <Unit name="V/(rad.s)"><BaseUnit kg="1" m="2" s="-4" A="-1" rad="-1"/></Unit>
    <Unit name="V/(N.s)"><BaseUnit m="1" s="-2" A="-1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors: bad parameters, wrong communication step, wrong calling sequence"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="x" valueReference="0" causality="input" variability="continuous" description="plant state x[1]: slider position (0 = mid-stroke) (the plant FMU's output of the same name)"><Real unit="m" start="0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="x_dot" valueReference="1" causality="input" variability="continuous" description="plant state x[2]: slider velocity (the plant FMU's output of the same name)"><Real unit="m/s" start="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="theta" valueReference="2" causality="input" variability="continuous" description="plant state x[3]: pendulum angle from the upright, positive towards +x (the plant FMU's output of the same name)"><Real unit="rad" start="0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="theta_dot" valueReference="3" causality="input" variability="continuous" description="plant state x[4]: pendulum angular velocity (the plant FMU's output of the same name)"><Real unit="rad/s" start="0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="F" valueReference="4" causality="input" variability="continuous" description="plant state x[5]: cylinder force A_p (p_A - p_B) (the plant FMU's output of the same name)"><Real unit="N" start="0"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="F_dot" valueReference="5" causality="input" variability="continuous" description="plant state x[6]: rate of the cylinder force (the plant FMU's output of the same name)"><Real unit="N/s" start="0"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="u_applied" valueReference="6" causality="input" variability="continuous" description="actuator value applied for the previous output: read when track is true (tracking anti-windup) and at the first step when bumpless is true"><Real unit="V" start="0"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="u" valueReference="10" causality="output" variability="discrete" initial="calculated" description="valve command u_k relative to the valve neutral: u_req limited to [u_min, u_max], then to the rate limit (the held value while fault)"><Real unit="V"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="u_req" valueReference="11" causality="output" variability="discrete" initial="calculated" description="requested (unlimited) output u_req_k = Kp.x_k + w_k"><Real unit="V"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="w" valueReference="12" causality="output" variability="discrete" initial="calculated" description="integrator state w_{k+1} after the step (V): w_{k+1} = w_k + Ts KI.x_k plus the anti-windup correction"><Real unit="V"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="Kp[1]" valueReference="20" causality="parameter" variability="tunable" initial="exact" description="proportional state gain on x (u = Kp x + KI integral x)"><Real unit="V/m" start="0"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="Kp[2]" valueReference="21" causality="parameter" variability="tunable" initial="exact" description="proportional state gain on x_dot (u = Kp x + KI integral x)"><Real unit="V.s/m" start="0"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="Kp[3]" valueReference="22" causality="parameter" variability="tunable" initial="exact" description="proportional state gain on theta (u = Kp x + KI integral x)"><Real unit="V/rad" start="0"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="Kp[4]" valueReference="23" causality="parameter" variability="tunable" initial="exact" description="proportional state gain on theta_dot (u = Kp x + KI integral x)"><Real unit="V.s/rad" start="0"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="Kp[5]" valueReference="24" causality="parameter" variability="tunable" initial="exact" description="proportional state gain on F (u = Kp x + KI integral x)"><Real unit="V/N" start="0"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="Kp[6]" valueReference="25" causality="parameter" variability="tunable" initial="exact" description="proportional state gain on F_dot (u = Kp x + KI integral x)"><Real unit="V.s/N" start="0"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="KI[1]" valueReference="30" causality="parameter" variability="tunable" initial="exact" description="integral state gain on x"><Real unit="V/(m.s)" start="0"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="KI[2]" valueReference="31" causality="parameter" variability="tunable" initial="exact" description="integral state gain on x_dot"><Real unit="V/m" start="0"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="KI[3]" valueReference="32" causality="parameter" variability="tunable" initial="exact" description="integral state gain on theta"><Real unit="V/(rad.s)" start="0"/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="KI[4]" valueReference="33" causality="parameter" variability="tunable" initial="exact" description="integral state gain on theta_dot"><Real unit="V/rad" start="0"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="KI[5]" valueReference="34" causality="parameter" variability="tunable" initial="exact" description="integral state gain on F"><Real unit="V/(N.s)" start="0"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="KI[6]" valueReference="35" causality="parameter" variability="tunable" initial="exact" description="integral state gain on F_dot"><Real unit="V/N" start="0"/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="Ts" valueReference="40" causality="parameter" variability="fixed" initial="exact" description="period: every fmi2DoStep must have this communication step"><Real unit="s" start="0.001"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="u_min" valueReference="41" causality="parameter" variability="fixed" initial="exact" description="lower output limit"><Real unit="V" start="-5"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="u_max" valueReference="42" causality="parameter" variability="fixed" initial="exact" description="upper output limit"><Real unit="V" start="5"/></ScalarVariable>
    <!-- 26 --><ScalarVariable name="rate_limit" valueReference="43" causality="parameter" variability="fixed" initial="exact" description="largest |du/dt| of the output; 0: no rate limit"><Real unit="V/s" start="0"/></ScalarVariable>
    <!-- 27 --><ScalarVariable name="Kb" valueReference="44" causality="parameter" variability="tunable" initial="exact" description="back-calculation / tracking gain"><Real unit="1/s" start="100"/></ScalarVariable>
    <!-- 28 --><ScalarVariable name="u_safe" valueReference="45" causality="parameter" variability="fixed" initial="exact" description="safe output (valve neutral 0 V): the output before the first step, after reset, and while fault with on_fault = 1"><Real unit="V" start="0"/></ScalarVariable>
    <!-- 29 --><ScalarVariable name="w0" valueReference="46" causality="parameter" variability="fixed" initial="exact" description="initial integrator value"><Real unit="V" start="0"/></ScalarVariable>
    <!-- 30 --><ScalarVariable name="w_reset" valueReference="47" causality="parameter" variability="tunable" initial="exact" description="integrator value set by the reset input"><Real unit="V" start="0"/></ScalarVariable>
    <!-- 31 --><ScalarVariable name="fault" valueReference="100" causality="input" variability="discrete" description="fault: the step gives the held output (on_fault) and leaves the integrator unchanged"><Boolean start="false"/></ScalarVariable>
    <!-- 32 --><ScalarVariable name="reset" valueReference="101" causality="input" variability="discrete" description="reset before the step: integrator to w_reset, last output to u_safe, flags cleared"><Boolean start="false"/></ScalarVariable>
    <!-- 33 --><ScalarVariable name="track" valueReference="102" causality="input" variability="discrete" description="u_applied holds the actuator value applied for the previous output (tracking anti-windup)"><Boolean start="false"/></ScalarVariable>
    <!-- 34 --><ScalarVariable name="bumpless" valueReference="110" causality="parameter" variability="fixed" initial="exact" description="bumpless start: the first step chooses w so that its output equals u_applied"><Boolean start="false"/></ScalarVariable>
    <!-- 35 --><ScalarVariable name="flags" valueReference="200" causality="output" variability="discrete" initial="calculated" description="status bits of the step: 1 saturated, 2 anti-windup acted, 4 held, 8 rate limited (pendhil.loop.FLAG_*)"><Integer/></ScalarVariable>
    <!-- 36 --><ScalarVariable name="steps" valueReference="201" causality="output" variability="discrete" initial="calculated" description="steps taken since initialisation (held steps included)"><Integer/></ScalarVariable>
    <!-- 37 --><ScalarVariable name="antiwindup" valueReference="210" causality="parameter" variability="fixed" initial="exact" description="anti-windup: 0 none, 1 clamping (conditional integration), 2 back-calculation (w += Ts Kb (u - u_req)), 3 tracking (the same with u_applied)"><Integer start="1" min="0" max="3"/></ScalarVariable>
    <!-- 38 --><ScalarVariable name="on_fault" valueReference="211" causality="parameter" variability="fixed" initial="exact" description="output while fault: 0 hold the last output, 1 the safe output u_safe"><Integer start="0" min="0" max="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="35" dependencies=""/>
      <Unknown index="36" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
