within DCT.Thermal;
model FixedTemperature "Boundary at a fixed temperature (ambient)"
  Interfaces.HeatPort port "Heat port";
  parameter Units.Temperature T = 293.15 "Boundary temperature";
equation
  port.T = T;
end FixedTemperature;
