within DCT.Thermal;
model ThermalConductor "Heat conduction with a constant conductance"
  extends Interfaces.PartialTwoHeatPorts;
  parameter Units.ThermalConductance G = 10 "Thermal conductance";
equation
  Q_flow = G*dT;
  annotation(Documentation(info="<html><p>Heat conduction with a constant conductance: Q_flow = G dT from port_a to port_b.</p></html>"));
end ThermalConductor;
