within DCT.Thermal;
model ThermalConductor "Heat conduction with a constant conductance"
  extends Interfaces.PartialTwoHeatPorts;
  parameter Units.ThermalConductance G = 10 "Thermal conductance";
equation
  Q_flow = G*dT;
end ThermalConductor;
