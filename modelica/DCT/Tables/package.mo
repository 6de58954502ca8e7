within DCT;
package Tables "Interpolation tables on given knots, written as array expressions the compiler takes"
  annotation(Documentation(info="<html><p>Linear interpolation on strictly increasing knots, held at the end values outside the
knots (clamped, as MSL's CombiTables with extrapolation = HoldLastPoint), written as array
expressions so that the tables are parameters of the FMU (tunable, as any parameter). The knot
spacing is a calculated parameter with a positive minimum, so knots that do not increase are an FMI
error naming the parameter at initialisation.</p></html>"));
end Tables;
