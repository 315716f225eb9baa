<?xml version="1.0" encoding="UTF-8"?>
<!-- generated from modelDescription.xml by fmu/fmi3/description.py: do not edit -->
<fmiModelDescription fmiVersion="3.0" modelName="DisturbanceSchedule" instantiationToken="{1acb3a77-636e-429b-ab6a-417d620d4e70}" description="Disturbance schedule of a pendhil scenario (pendhil.scenario.build.DisturbanceSchedule): piecewise-constant F_dist and tau_dist from a table of change points. Template: no change point (both 0); `pendhil export system` writes a scenario's." generationTool="pendhil fmu/ (hand-written C)" version="0.1.0" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="DisturbanceSchedule" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="false" />
  <UnitDefinitions>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2" />
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2" />
    </Unit>
    <Unit name="s">
      <BaseUnit s="1" />
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors: bad parameters, wrong calling sequence" />
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.001" />
  <ModelVariables>
    <Float64 name="time" valueReference="1000000" causality="independent" variability="continuous" unit="s" description="simulation time" />
    <Float64 name="F_dist" valueReference="0" causality="output" variability="discrete" description="force on the slider, +x (to the plant's input of the same name)" unit="N" />
    <Float64 name="tau_dist" valueReference="1" causality="output" variability="discrete" description="torque on the pendulum, +theta (to the plant's input of the same name)" unit="N.m" />
    <Float64 name="Ts" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="sample period: the schedule is read at k.Ts, k = nearbyint(t/Ts), as pendhil's loop reads it (0: at the communication time as it is)" unit="s" start="0" />
    <Int32 name="n" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="number of change points in the table (0..32)" start="0" />
    <Float64 name="t_edge[1]" valueReference="100" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[2]" valueReference="101" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[3]" valueReference="102" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[4]" valueReference="103" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[5]" valueReference="104" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[6]" valueReference="105" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[7]" valueReference="106" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[8]" valueReference="107" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[9]" valueReference="108" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[10]" valueReference="109" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[11]" valueReference="110" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[12]" valueReference="111" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[13]" valueReference="112" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[14]" valueReference="113" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[15]" valueReference="114" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[16]" valueReference="115" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[17]" valueReference="116" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[18]" valueReference="117" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[19]" valueReference="118" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[20]" valueReference="119" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[21]" valueReference="120" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[22]" valueReference="121" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[23]" valueReference="122" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[24]" valueReference="123" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[25]" valueReference="124" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[26]" valueReference="125" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[27]" valueReference="126" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[28]" valueReference="127" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[29]" valueReference="128" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[30]" valueReference="129" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[31]" valueReference="130" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="t_edge[32]" valueReference="131" causality="parameter" variability="fixed" initial="exact" description="change point: from this time on (s, strictly increasing) the outputs are F_value, tau_value of this row" unit="s" start="0" />
    <Float64 name="F_value[1]" valueReference="200" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[2]" valueReference="201" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[3]" valueReference="202" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[4]" valueReference="203" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[5]" valueReference="204" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[6]" valueReference="205" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[7]" valueReference="206" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[8]" valueReference="207" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[9]" valueReference="208" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[10]" valueReference="209" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[11]" valueReference="210" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[12]" valueReference="211" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[13]" valueReference="212" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[14]" valueReference="213" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[15]" valueReference="214" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[16]" valueReference="215" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[17]" valueReference="216" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[18]" valueReference="217" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[19]" valueReference="218" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[20]" valueReference="219" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[21]" valueReference="220" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[22]" valueReference="221" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[23]" valueReference="222" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[24]" valueReference="223" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[25]" valueReference="224" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[26]" valueReference="225" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[27]" valueReference="226" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[28]" valueReference="227" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[29]" valueReference="228" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[30]" valueReference="229" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[31]" valueReference="230" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="F_value[32]" valueReference="231" causality="parameter" variability="fixed" initial="exact" description="F_dist from t_edge of this row on" unit="N" start="0" />
    <Float64 name="tau_value[1]" valueReference="300" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[2]" valueReference="301" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[3]" valueReference="302" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[4]" valueReference="303" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[5]" valueReference="304" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[6]" valueReference="305" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[7]" valueReference="306" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[8]" valueReference="307" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[9]" valueReference="308" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[10]" valueReference="309" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[11]" valueReference="310" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[12]" valueReference="311" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[13]" valueReference="312" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[14]" valueReference="313" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[15]" valueReference="314" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[16]" valueReference="315" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[17]" valueReference="316" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[18]" valueReference="317" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[19]" valueReference="318" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[20]" valueReference="319" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[21]" valueReference="320" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[22]" valueReference="321" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[23]" valueReference="322" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[24]" valueReference="323" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[25]" valueReference="324" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[26]" valueReference="325" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[27]" valueReference="326" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[28]" valueReference="327" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[29]" valueReference="328" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[30]" valueReference="329" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[31]" valueReference="330" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
    <Float64 name="tau_value[32]" valueReference="331" causality="parameter" variability="fixed" initial="exact" description="tau_dist from t_edge of this row on" unit="N.m" start="0" />
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0" dependencies="" />
    <Output valueReference="1" dependencies="" />
    <InitialUnknown valueReference="0" />
    <InitialUnknown valueReference="1" />
  </ModelStructure>
</fmiModelDescription>
