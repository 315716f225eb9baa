<?xml version="1.0" encoding="UTF-8"?>
<!-- generated from modelDescription.xml by fmu/fmi3/description.py: do not edit -->
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="PneumaticPendulum">
    <SourceFileSet language="C99" compilerOptions="-ffp-contract=off">
      <SourceFile name="model.c" />
      <SourceFile name="check.c" />
      <SourceFile name="solver.c" />
      <SourceFile name="variables.c" />
      <SourceFile name="fmi3.c" />
      <SourceFile name="fmi3_modes.c" />
      <SourceFile name="fmi3_values.c" />
    </SourceFileSet>
  </BuildConfiguration>
</fmiBuildDescription>
