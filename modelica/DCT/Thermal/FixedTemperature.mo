within DCT.Thermal;
model FixedTemperature "Boundary at a fixed temperature (ambient)"
  Interfaces.HeatPort port "Heat port";
  parameter Units.Temperature T = 293.15 "Boundary temperature";
equation
  port.T = T;
  annotation(Documentation(info="<html><p>A boundary at a fixed temperature (the ambient): it takes any heat flow.</p></html>"));
end FixedTemperature;
