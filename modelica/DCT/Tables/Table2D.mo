within DCT.Tables;
block Table2D "2-D bilinear interpolation y(u1, u2) on strictly increasing knots, held at the edges outside them"
  parameter Real knots_1[:] = {0, 1} "Values of the first input at the table rows, strictly increasing";
  parameter Real knots_2[:] = {0, 1} "Values of the second input at the table columns, strictly increasing";
  parameter Real values[size(knots_1, 1), size(knots_2, 1)] = {{0, 0}, {0, 1}} "Table values, values[i, j] at (knots_1[i], knots_2[j])";
  input Real u1 "First input (rows)";
  input Real u2 "Second input (columns)";
  output Real y "Value interpolated at (u1, u2)";
protected
  parameter Real spacing_1[size(knots_1, 1) - 1](each min=1e-12) = {knots_1[i + 1] - knots_1[i] for i in 1:size(knots_1, 1) - 1}
    "Row knot spacing, positive when the knots increase";
  parameter Real spacing_2[size(knots_2, 1) - 1](each min=1e-12) = {knots_2[j + 1] - knots_2[j] for j in 1:size(knots_2, 1) - 1}
    "Column knot spacing, positive when the knots increase";
  Real weight_1[size(knots_1, 1)] "Weight of each row: hat functions of u1, two of them non-zero, summing to 1";
  Real weight_2[size(knots_2, 1)] "Weight of each column: hat functions of u2";
equation
  // hat function of knot i = (how far u is along interval i-1) - (how far along interval i)
  weight_1[1] = 1 - noEvent(min(1, max(0, (u1 - knots_1[1])/spacing_1[1])));
  for i in 2:size(knots_1, 1) - 1 loop
    weight_1[i] = noEvent(min(1, max(0, (u1 - knots_1[i - 1])/spacing_1[i - 1])))
      - noEvent(min(1, max(0, (u1 - knots_1[i])/spacing_1[i])));
  end for;
  weight_1[size(knots_1, 1)] = noEvent(min(1, max(0, (u1 - knots_1[size(knots_1, 1) - 1])/spacing_1[size(knots_1, 1) - 1])));
  weight_2[1] = 1 - noEvent(min(1, max(0, (u2 - knots_2[1])/spacing_2[1])));
  for j in 2:size(knots_2, 1) - 1 loop
    weight_2[j] = noEvent(min(1, max(0, (u2 - knots_2[j - 1])/spacing_2[j - 1])))
      - noEvent(min(1, max(0, (u2 - knots_2[j])/spacing_2[j])));
  end for;
  weight_2[size(knots_2, 1)] = noEvent(min(1, max(0, (u2 - knots_2[size(knots_2, 1) - 1])/spacing_2[size(knots_2, 1) - 1])));
  y = sum(values[i, j]*weight_1[i]*weight_2[j] for i in 1:size(knots_1, 1), j in 1:size(knots_2, 1));
  annotation(Documentation(info="<html><p>Bilinear y(u1, u2) on strictly increasing knots in each input: each input gives its
rows (columns) a hat-function weight, two of them non-zero and summing to one, and y is the
weighted sum of the table values. Outside the knots the edge values hold.</p></html>"));
end Table2D;
