package DCTTests "Compiler probes for the DCT library: small models that each exercise one feature the Driveline needs"
  annotation(Documentation(info="<html><p>Models that test the compiler and the FMU pipeline rather than
demonstrate the library (as the Modelica Standard Library keeps its test models apart from
<code>Modelica.Mechanics.Rotational.Examples</code>): matrix expressions, a nonlinear algebraic loop,
component arrays with connections in loops, and interpolation tables. Each is compiled to an FMU by
<code>dct-cosim build DCTTests.&lt;Name&gt;</code> and checked against its analytic solution in
<code>tests/test_tables.py</code>.</p></html>"));
end DCTTests;
