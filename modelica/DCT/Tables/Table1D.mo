within DCT.Tables;
block Table1D "1-D linear interpolation y(u) on strictly increasing knots, held at the end values outside them"
  parameter Real knots[:] = {0, 1} "Input values of the table, strictly increasing";
  parameter Real values[size(knots, 1)] = {0, 1} "Table values at the knots";
  input Real u "Input";
  output Real y "Value interpolated at u";
protected
  parameter Real spacing[size(knots, 1) - 1](each min=1e-12) = {knots[i + 1] - knots[i] for i in 1:size(knots, 1) - 1}
    "Knot spacing, positive when the knots increase";
equation
  // Sum of the rises of each interval times how far u has gone along it (0..1): one
  // expression, event free, no extra unknowns; exact at the first knot and beyond the ends.
  y = values[1] + sum((values[i + 1] - values[i])*noEvent(min(1, max(0, (u - knots[i])/spacing[i])))
    for i in 1:size(knots, 1) - 1);
  annotation(Documentation(info="<html><p>Piecewise-linear y(u) on strictly increasing knots: values[1] plus, over each knot
interval, its rise times the clamped fraction of the interval u has passed. Outside the knots the
end values hold. No events: the kink at a knot is resolved by the integrator's error control.</p></html>"));
end Table1D;
