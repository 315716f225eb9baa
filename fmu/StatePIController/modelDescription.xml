<?xml version="1.0" encoding="UTF-8"?>
<!-- Keep in step with the ValueReference enum of config.h (tests/export/test_controller_fmu.py checks it); the guid is written only here (CMake generates fmu_guid.h from it). `pendhil export controller` rewrites the start values and the description with the design. -->
<fmiModelDescription fmiVersion="2.0" modelName="StatePIController"
  guid="{4c718d50-367f-4daf-8212-8a9772e88f44}"
  description="Discrete state-PI controller of pendhil (pendhil.control.StatePI): u = Kp x + w, w += Ts KI x, output limits, rate limit, anti-windup, fault hold. Template gains 0: export a designed controller with `pendhil export controller`."
  generationTool="pendhil fmu/ (hand-written C)" version="0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="StatePIController" canHandleVariableCommunicationStepSize="false" canGetAndSetFMUstate="true" canSerializeFMUstate="true">
    <SourceFiles><File name="model.c"/><File name="estimator.c"/><File name="fmi2.c"/><File name="fmi2_modes.c"/><File name="fmi2_state.c"/></SourceFiles>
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
    <Unit name="1"/>
    <Unit name="Pa"><BaseUnit kg="1" m="-1" s="-2"/></Unit>
    <Unit name="m2"><BaseUnit m="2"/></Unit>
    <Unit name="V/(N.s)"><BaseUnit m="1" s="-2" A="-1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors: bad parameters, wrong communication step, wrong calling sequence"/>
    <Category name="logStatusWarning" description="warnings: a step held because Kp.x or Ts.KI.x overflowed (absurd inputs)"/>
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
    <!-- 35 --><ScalarVariable name="init_from_first" valueReference="111" causality="parameter" variability="fixed" initial="exact" description="with the estimator: the first valid measurement sets x_hat = Cpinv y"><Boolean start="true"/></ScalarVariable>
    <!-- 36 --><ScalarVariable name="x_hat[1]" valueReference="250" causality="output" variability="discrete" initial="calculated" description="the state x the block fed back in the last step: the input x, or its estimate with the estimator inside"><Real unit="m"/></ScalarVariable>
    <!-- 37 --><ScalarVariable name="x_hat[2]" valueReference="251" causality="output" variability="discrete" initial="calculated" description="the state x_dot the block fed back in the last step: the input x_dot, or its estimate with the estimator inside"><Real unit="m/s"/></ScalarVariable>
    <!-- 38 --><ScalarVariable name="x_hat[3]" valueReference="252" causality="output" variability="discrete" initial="calculated" description="the state theta the block fed back in the last step: the input theta, or its estimate with the estimator inside"><Real unit="rad"/></ScalarVariable>
    <!-- 39 --><ScalarVariable name="x_hat[4]" valueReference="253" causality="output" variability="discrete" initial="calculated" description="the state theta_dot the block fed back in the last step: the input theta_dot, or its estimate with the estimator inside"><Real unit="rad/s"/></ScalarVariable>
    <!-- 40 --><ScalarVariable name="x_hat[5]" valueReference="254" causality="output" variability="discrete" initial="calculated" description="the state F the block fed back in the last step: the input F, or its estimate with the estimator inside"><Real unit="N"/></ScalarVariable>
    <!-- 41 --><ScalarVariable name="x_hat[6]" valueReference="255" causality="output" variability="discrete" initial="calculated" description="the state F_dot the block fed back in the last step: the input F_dot, or its estimate with the estimator inside"><Real unit="N/s"/></ScalarVariable>
    <!-- 42 --><ScalarVariable name="flags" valueReference="200" causality="output" variability="discrete" initial="calculated" description="status bits of the step: 1 saturated, 2 anti-windup acted, 4 held, 8 rate limited (pendhil.loop.FLAG_*)"><Integer/></ScalarVariable>
    <!-- 43 --><ScalarVariable name="steps" valueReference="201" causality="output" variability="discrete" initial="calculated" description="steps taken since initialisation (held steps included)"><Integer/></ScalarVariable>
    <!-- 44 --><ScalarVariable name="antiwindup" valueReference="210" causality="parameter" variability="fixed" initial="exact" description="anti-windup: 0 none, 1 clamping (conditional integration), 2 back-calculation (w += Ts Kb (u - u_req)), 3 tracking (the same with u_applied)"><Integer start="1" min="0" max="3"/></ScalarVariable>
    <!-- 45 --><ScalarVariable name="on_fault" valueReference="211" causality="parameter" variability="fixed" initial="exact" description="output while fault: 0 hold the last output, 1 the safe output u_safe"><Integer start="0" min="0" max="1"/></ScalarVariable>
    <!-- 46 --><ScalarVariable name="estimator" valueReference="212" causality="parameter" variability="fixed" initial="exact" description="0: the inputs x ... F_dot are the state; 1: the linear observer inside (pendhil.control.Estimator), the inputs x, theta, F are the measurements y and x_dot, theta_dot, F_dot are not used"><Integer start="0" min="0" max="1"/></ScalarVariable>
    <!-- 47 --><ScalarVariable name="Phi[1,1]" valueReference="300" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 48 --><ScalarVariable name="Phi[1,2]" valueReference="301" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 49 --><ScalarVariable name="Phi[1,3]" valueReference="302" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 50 --><ScalarVariable name="Phi[1,4]" valueReference="303" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 51 --><ScalarVariable name="Phi[1,5]" valueReference="304" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 52 --><ScalarVariable name="Phi[1,6]" valueReference="305" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 53 --><ScalarVariable name="Phi[2,1]" valueReference="306" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 54 --><ScalarVariable name="Phi[2,2]" valueReference="307" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 55 --><ScalarVariable name="Phi[2,3]" valueReference="308" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 56 --><ScalarVariable name="Phi[2,4]" valueReference="309" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 57 --><ScalarVariable name="Phi[2,5]" valueReference="310" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 58 --><ScalarVariable name="Phi[2,6]" valueReference="311" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 59 --><ScalarVariable name="Phi[3,1]" valueReference="312" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 60 --><ScalarVariable name="Phi[3,2]" valueReference="313" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 61 --><ScalarVariable name="Phi[3,3]" valueReference="314" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 62 --><ScalarVariable name="Phi[3,4]" valueReference="315" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 63 --><ScalarVariable name="Phi[3,5]" valueReference="316" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 64 --><ScalarVariable name="Phi[3,6]" valueReference="317" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 65 --><ScalarVariable name="Phi[4,1]" valueReference="318" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 66 --><ScalarVariable name="Phi[4,2]" valueReference="319" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 67 --><ScalarVariable name="Phi[4,3]" valueReference="320" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 68 --><ScalarVariable name="Phi[4,4]" valueReference="321" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 69 --><ScalarVariable name="Phi[4,5]" valueReference="322" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 70 --><ScalarVariable name="Phi[4,6]" valueReference="323" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 71 --><ScalarVariable name="Phi[5,1]" valueReference="324" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 72 --><ScalarVariable name="Phi[5,2]" valueReference="325" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 73 --><ScalarVariable name="Phi[5,3]" valueReference="326" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 74 --><ScalarVariable name="Phi[5,4]" valueReference="327" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 75 --><ScalarVariable name="Phi[5,5]" valueReference="328" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 76 --><ScalarVariable name="Phi[5,6]" valueReference="329" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 77 --><ScalarVariable name="Phi[6,1]" valueReference="330" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 78 --><ScalarVariable name="Phi[6,2]" valueReference="331" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 79 --><ScalarVariable name="Phi[6,3]" valueReference="332" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 80 --><ScalarVariable name="Phi[6,4]" valueReference="333" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 81 --><ScalarVariable name="Phi[6,5]" valueReference="334" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 82 --><ScalarVariable name="Phi[6,6]" valueReference="335" causality="parameter" variability="fixed" initial="exact" description="observer: Phi = (I - M C) Ad (correction step)"><Real start="0"/></ScalarVariable>
    <!-- 83 --><ScalarVariable name="Gam[1]" valueReference="340" causality="parameter" variability="fixed" initial="exact" description="observer: Gam = (I - M C) Bd"><Real start="0"/></ScalarVariable>
    <!-- 84 --><ScalarVariable name="Gam[2]" valueReference="341" causality="parameter" variability="fixed" initial="exact" description="observer: Gam = (I - M C) Bd"><Real start="0"/></ScalarVariable>
    <!-- 85 --><ScalarVariable name="Gam[3]" valueReference="342" causality="parameter" variability="fixed" initial="exact" description="observer: Gam = (I - M C) Bd"><Real start="0"/></ScalarVariable>
    <!-- 86 --><ScalarVariable name="Gam[4]" valueReference="343" causality="parameter" variability="fixed" initial="exact" description="observer: Gam = (I - M C) Bd"><Real start="0"/></ScalarVariable>
    <!-- 87 --><ScalarVariable name="Gam[5]" valueReference="344" causality="parameter" variability="fixed" initial="exact" description="observer: Gam = (I - M C) Bd"><Real start="0"/></ScalarVariable>
    <!-- 88 --><ScalarVariable name="Gam[6]" valueReference="345" causality="parameter" variability="fixed" initial="exact" description="observer: Gam = (I - M C) Bd"><Real start="0"/></ScalarVariable>
    <!-- 89 --><ScalarVariable name="M[1,1]" valueReference="350" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 90 --><ScalarVariable name="M[1,2]" valueReference="351" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 91 --><ScalarVariable name="M[1,3]" valueReference="352" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 92 --><ScalarVariable name="M[2,1]" valueReference="353" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 93 --><ScalarVariable name="M[2,2]" valueReference="354" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 94 --><ScalarVariable name="M[2,3]" valueReference="355" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 95 --><ScalarVariable name="M[3,1]" valueReference="356" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 96 --><ScalarVariable name="M[3,2]" valueReference="357" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 97 --><ScalarVariable name="M[3,3]" valueReference="358" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 98 --><ScalarVariable name="M[4,1]" valueReference="359" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 99 --><ScalarVariable name="M[4,2]" valueReference="360" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 100 --><ScalarVariable name="M[4,3]" valueReference="361" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 101 --><ScalarVariable name="M[5,1]" valueReference="362" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 102 --><ScalarVariable name="M[5,2]" valueReference="363" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 103 --><ScalarVariable name="M[5,3]" valueReference="364" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 104 --><ScalarVariable name="M[6,1]" valueReference="365" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 105 --><ScalarVariable name="M[6,2]" valueReference="366" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 106 --><ScalarVariable name="M[6,3]" valueReference="367" causality="parameter" variability="fixed" initial="exact" description="observer gain on y = [x, theta, F]"><Real start="0"/></ScalarVariable>
    <!-- 107 --><ScalarVariable name="Ad[1,1]" valueReference="370" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 108 --><ScalarVariable name="Ad[1,2]" valueReference="371" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 109 --><ScalarVariable name="Ad[1,3]" valueReference="372" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 110 --><ScalarVariable name="Ad[1,4]" valueReference="373" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 111 --><ScalarVariable name="Ad[1,5]" valueReference="374" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 112 --><ScalarVariable name="Ad[1,6]" valueReference="375" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 113 --><ScalarVariable name="Ad[2,1]" valueReference="376" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 114 --><ScalarVariable name="Ad[2,2]" valueReference="377" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 115 --><ScalarVariable name="Ad[2,3]" valueReference="378" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 116 --><ScalarVariable name="Ad[2,4]" valueReference="379" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 117 --><ScalarVariable name="Ad[2,5]" valueReference="380" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 118 --><ScalarVariable name="Ad[2,6]" valueReference="381" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 119 --><ScalarVariable name="Ad[3,1]" valueReference="382" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 120 --><ScalarVariable name="Ad[3,2]" valueReference="383" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 121 --><ScalarVariable name="Ad[3,3]" valueReference="384" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 122 --><ScalarVariable name="Ad[3,4]" valueReference="385" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 123 --><ScalarVariable name="Ad[3,5]" valueReference="386" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 124 --><ScalarVariable name="Ad[3,6]" valueReference="387" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 125 --><ScalarVariable name="Ad[4,1]" valueReference="388" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 126 --><ScalarVariable name="Ad[4,2]" valueReference="389" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 127 --><ScalarVariable name="Ad[4,3]" valueReference="390" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 128 --><ScalarVariable name="Ad[4,4]" valueReference="391" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 129 --><ScalarVariable name="Ad[4,5]" valueReference="392" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 130 --><ScalarVariable name="Ad[4,6]" valueReference="393" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 131 --><ScalarVariable name="Ad[5,1]" valueReference="394" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 132 --><ScalarVariable name="Ad[5,2]" valueReference="395" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 133 --><ScalarVariable name="Ad[5,3]" valueReference="396" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 134 --><ScalarVariable name="Ad[5,4]" valueReference="397" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 135 --><ScalarVariable name="Ad[5,5]" valueReference="398" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 136 --><ScalarVariable name="Ad[5,6]" valueReference="399" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 137 --><ScalarVariable name="Ad[6,1]" valueReference="400" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 138 --><ScalarVariable name="Ad[6,2]" valueReference="401" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 139 --><ScalarVariable name="Ad[6,3]" valueReference="402" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 140 --><ScalarVariable name="Ad[6,4]" valueReference="403" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 141 --><ScalarVariable name="Ad[6,5]" valueReference="404" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 142 --><ScalarVariable name="Ad[6,6]" valueReference="405" causality="parameter" variability="fixed" initial="exact" description="observer: discrete plant matrix (prediction without a valid measurement)"><Real start="0"/></ScalarVariable>
    <!-- 143 --><ScalarVariable name="Bd[1]" valueReference="410" causality="parameter" variability="fixed" initial="exact" description="observer: discrete input vector"><Real start="0"/></ScalarVariable>
    <!-- 144 --><ScalarVariable name="Bd[2]" valueReference="411" causality="parameter" variability="fixed" initial="exact" description="observer: discrete input vector"><Real start="0"/></ScalarVariable>
    <!-- 145 --><ScalarVariable name="Bd[3]" valueReference="412" causality="parameter" variability="fixed" initial="exact" description="observer: discrete input vector"><Real start="0"/></ScalarVariable>
    <!-- 146 --><ScalarVariable name="Bd[4]" valueReference="413" causality="parameter" variability="fixed" initial="exact" description="observer: discrete input vector"><Real start="0"/></ScalarVariable>
    <!-- 147 --><ScalarVariable name="Bd[5]" valueReference="414" causality="parameter" variability="fixed" initial="exact" description="observer: discrete input vector"><Real start="0"/></ScalarVariable>
    <!-- 148 --><ScalarVariable name="Bd[6]" valueReference="415" causality="parameter" variability="fixed" initial="exact" description="observer: discrete input vector"><Real start="0"/></ScalarVariable>
    <!-- 149 --><ScalarVariable name="Cpinv[1,1]" valueReference="420" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 150 --><ScalarVariable name="Cpinv[1,2]" valueReference="421" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 151 --><ScalarVariable name="Cpinv[1,3]" valueReference="422" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 152 --><ScalarVariable name="Cpinv[2,1]" valueReference="423" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 153 --><ScalarVariable name="Cpinv[2,2]" valueReference="424" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 154 --><ScalarVariable name="Cpinv[2,3]" valueReference="425" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 155 --><ScalarVariable name="Cpinv[3,1]" valueReference="426" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 156 --><ScalarVariable name="Cpinv[3,2]" valueReference="427" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 157 --><ScalarVariable name="Cpinv[3,3]" valueReference="428" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 158 --><ScalarVariable name="Cpinv[4,1]" valueReference="429" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 159 --><ScalarVariable name="Cpinv[4,2]" valueReference="430" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 160 --><ScalarVariable name="Cpinv[4,3]" valueReference="431" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 161 --><ScalarVariable name="Cpinv[5,1]" valueReference="432" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 162 --><ScalarVariable name="Cpinv[5,2]" valueReference="433" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 163 --><ScalarVariable name="Cpinv[5,3]" valueReference="434" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 164 --><ScalarVariable name="Cpinv[6,1]" valueReference="435" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 165 --><ScalarVariable name="Cpinv[6,2]" valueReference="436" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 166 --><ScalarVariable name="Cpinv[6,3]" valueReference="437" causality="parameter" variability="fixed" initial="exact" description="observer: pinv(C), the first estimate from the first valid y"><Real start="0"/></ScalarVariable>
    <!-- 167 --><ScalarVariable name="x_hat0[1]" valueReference="440" causality="parameter" variability="fixed" initial="exact" description="observer: initial estimate"><Real start="0"/></ScalarVariable>
    <!-- 168 --><ScalarVariable name="x_hat0[2]" valueReference="441" causality="parameter" variability="fixed" initial="exact" description="observer: initial estimate"><Real start="0"/></ScalarVariable>
    <!-- 169 --><ScalarVariable name="x_hat0[3]" valueReference="442" causality="parameter" variability="fixed" initial="exact" description="observer: initial estimate"><Real start="0"/></ScalarVariable>
    <!-- 170 --><ScalarVariable name="x_hat0[4]" valueReference="443" causality="parameter" variability="fixed" initial="exact" description="observer: initial estimate"><Real start="0"/></ScalarVariable>
    <!-- 171 --><ScalarVariable name="x_hat0[5]" valueReference="444" causality="parameter" variability="fixed" initial="exact" description="observer: initial estimate"><Real start="0"/></ScalarVariable>
    <!-- 172 --><ScalarVariable name="x_hat0[6]" valueReference="445" causality="parameter" variability="fixed" initial="exact" description="observer: initial estimate"><Real start="0"/></ScalarVariable>
    <!-- 173 --><ScalarVariable name="p_A" valueReference="7" causality="input" variability="continuous" description="chamber A pressure, absolute (the plant FMU's output of the same name): with sensors = 1 the measured force is A_p (p_A - p_B) from its pressure counts"><Real unit="Pa" start="0"/></ScalarVariable>
    <!-- 174 --><ScalarVariable name="p_B" valueReference="8" causality="input" variability="continuous" description="chamber B pressure, absolute (the plant FMU's output of the same name), see p_A"><Real unit="Pa" start="0"/></ScalarVariable>
    <!-- 175 --><ScalarVariable name="sensors" valueReference="213" causality="parameter" variability="fixed" initial="exact" description="how the observer measures y = [x, theta, F] from the inputs: 0 exact; 1 the wire (pendhil.cosim.rig.WireSensors: x, theta rounded to encoder counts q_x, q_theta and saturated at [count_min, count_max], F = A_p (p_A - p_B) from pressure counts q_p in [0, p_count_max]); 2 rounded to steps q_x, q_theta, q_F (pendhil.cosim.rig.QuantisingSensors without noise; 0: none). 1 and 2 need estimator = 1"><Integer start="0" min="0" max="2"/></ScalarVariable>
    <!-- 176 --><ScalarVariable name="q_x" valueReference="460" causality="parameter" variability="fixed" initial="exact" description="sensor model: position resolution (the DBC's Position scale)"><Real unit="m" start="1e-05"/></ScalarVariable>
    <!-- 177 --><ScalarVariable name="q_theta" valueReference="461" causality="parameter" variability="fixed" initial="exact" description="sensor model: angle resolution (the DBC's Angle scale)"><Real unit="rad" start="0.00015707963267948965"/></ScalarVariable>
    <!-- 178 --><ScalarVariable name="q_F" valueReference="462" causality="parameter" variability="fixed" initial="exact" description="sensor model (sensors = 2): force step (0: none)"><Real unit="N" start="0"/></ScalarVariable>
    <!-- 179 --><ScalarVariable name="q_p" valueReference="463" causality="parameter" variability="fixed" initial="exact" description="sensor model (sensors = 1): pressure resolution (the DBC's PressureA/B scale)"><Real unit="Pa" start="20"/></ScalarVariable>
    <!-- 180 --><ScalarVariable name="A_p" valueReference="464" causality="parameter" variability="fixed" initial="exact" description="sensor model (sensors = 1): piston area of F = A_p (p_A - p_B)"><Real unit="m2" start="0.00018"/></ScalarVariable>
    <!-- 181 --><ScalarVariable name="count_min" valueReference="465" causality="parameter" variability="fixed" initial="exact" description="sensor model (sensors = 1): lowest encoder count of x and theta (the DBC's raw minimum)"><Real unit="1" start="-32768"/></ScalarVariable>
    <!-- 182 --><ScalarVariable name="count_max" valueReference="466" causality="parameter" variability="fixed" initial="exact" description="sensor model (sensors = 1): highest encoder count of x and theta (the DBC's raw maximum)"><Real unit="1" start="32767"/></ScalarVariable>
    <!-- 183 --><ScalarVariable name="p_count_max" valueReference="467" causality="parameter" variability="fixed" initial="exact" description="sensor model (sensors = 1): highest pressure count (the lowest is 0)"><Real unit="1" start="65535"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="42" dependencies=""/>
      <Unknown index="43" dependencies=""/>
      <Unknown index="36" dependencies=""/>
      <Unknown index="37" dependencies=""/>
      <Unknown index="38" dependencies=""/>
      <Unknown index="39" dependencies=""/>
      <Unknown index="40" dependencies=""/>
      <Unknown index="41" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
