within DCT.Thermal;
model HeatCapacitor "Lumped thermal mass: heat capacity at one temperature"
  Interfaces.HeatPort port "Heat port";
  parameter Units.HeatCapacity C(min=1e-9) = 1000 "Heat capacity (mass times specific heat)";
  parameter Units.Temperature T_start = 293.15 "Temperature at the start";
  Units.Temperature T(start=T_start) "Temperature";
equation
  port.T = T;
  C*der(T) = port.Q_flow;
  annotation(Documentation(info="<html><p>A lumped thermal mass at one temperature: C der(T) is the heat flow into its port.</p></html>"));
end HeatCapacitor;
