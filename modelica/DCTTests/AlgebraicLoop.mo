within DCTTests;
model AlgebraicLoop "Two coupled nonlinear algebraic equations beside a state: the coupled-block Newton path"
  parameter Real a = 2 "Coupling coefficient";
  input Real u(start=1) "Input";
  Real x(start=0.5) "State decaying towards the loop's solution";
  output Real y1(start=1) "First unknown of the loop";
  output Real y2(start=1) "Second unknown of the loop";
equation
  // y1 and y2 appear in both equations nonlinearly: one 2x2 BLT block
  y1 + a*y2*y2*y2 = u + x;
  y1*y1*y1 - y2 + exp(0.1*y1*y2) = 2*u;
  der(x) = -x + 0.1*y1;
  annotation(Documentation(info="<html><p>A nonlinear algebraic loop of two equations in two unknowns driven by a state: the generated Newton solve, checked against the equations' residuals at every output.</p></html>"));
end AlgebraicLoop;
