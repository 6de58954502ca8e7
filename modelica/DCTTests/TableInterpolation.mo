within DCTTests;
model TableInterpolation "A 1-D and a 2-D table driven by two inputs (no units: also the unit-less test model)"
  DCT.Tables.Table1D curve(knots={-1, 0, 0.5, 2, 3.5}, values={2, -1, 4, 4.5, 0}) "1-D table";
  DCT.Tables.Table2D map(knots_1={0, 1, 3}, knots_2={-2, 0, 1, 4},
    values={{1, 2, 3, 4}, {2, 2, -1, 0}, {5, 6, 7, 9}}) "2-D table";
  input Real u1(start=0) "First input";
  input Real u2(start=0) "Second input";
  output Real y_curve "1-D table at u1";
  output Real y_map "2-D table at (u1, u2)";
equation
  curve.u = u1;
  map.u1 = u1;
  map.u2 = u2;
  y_curve = curve.y;
  y_map = map.y;
  annotation(Documentation(info="<html><p>A 1-D and a 2-D table driven by two inputs, the unit-less test model: interpolation at and between the knots and the held values outside them, checked point by point.</p></html>"));
end TableInterpolation;
