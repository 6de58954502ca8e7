within DCT;
package Tables "Interpolation tables on given knots, written as array expressions the compiler takes"
  annotation(Documentation(info="Linear interpolation on strictly increasing knots, held at the end values
outside the knots (clamped, as MSL's CombiTables with extrapolation = HoldLastPoint). The
knot spacing is a calculated parameter with a positive minimum, so knots that do not
increase are an FMI error naming the parameter at initialization."));
end Tables;
