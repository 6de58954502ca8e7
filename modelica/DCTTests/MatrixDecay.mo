within DCTTests;
model MatrixDecay "Linear system der(x) = -A*x + b with a matrix parameter: the tensor ops of array expressions"
  parameter Real A[2, 2] = {{1, 2}, {3, 4}} "System matrix";
  parameter Real b[2] = {1, 1} "Constant input";
  Real x[2](each start=1) "State vector";
  output Real x_sum "Sum of the states";
  output Real x_dot_b "Scalar product of the states and b";
equation
  der(x) = -A*x + b;
  x_sum = sum(x);
  x_dot_b = x*b;
  annotation(Documentation(info="<html><p>A linear system der(x) = -A x + b with a matrix parameter and the sum and scalar product of the state vector as outputs: the compiler's array expressions, checked against the matrix exponential solution.</p></html>"));
end MatrixDecay;
