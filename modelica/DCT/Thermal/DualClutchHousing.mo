within DCT.Thermal;
model DualClutchHousing "Heat paths of a dry dual clutch: two facings, two pressure plates, the shared centre plate, the housing and ambient"
  Interfaces.HeatPort port_clutch1 "Friction interface of CL1: its dissipated power flows in here";
  Interfaces.HeatPort port_clutch2 "Friction interface of CL2: its dissipated power flows in here";
  parameter Units.Temperature T_ambient = 293.15 "Ambient (and start) temperature";
  parameter Units.HeatCapacity C_facing(min=1e-9) = 40 "Facing and surface layer of each friction interface";
  parameter Units.HeatCapacity C_pressurePlate(min=1e-9) = 1150 "Each pressure plate (about 2.5 kg of cast iron)";
  parameter Units.HeatCapacity C_centrePlate(min=1e-9) = 2070 "Centre plate shared by both clutches (about 4.5 kg of cast iron)";
  parameter Units.HeatCapacity C_housing(min=1e-9) = 7200 "Clutch housing and bell (about 8 kg of aluminium)";
  parameter Units.ThermalConductance G_facing = 30 "Conduction from a facing into each plate it touches";
  parameter Units.ThermalConductance G_plate_0 = 2 "Plate to housing through the air in the bell, clutch at rest";
  parameter Real G_plate_speed(unit="W.s/(K.rad)", min=0) = 0.02 "Plate to housing conductance growth with the clutch speed";
  parameter Units.ThermalConductance G_ambient_0 = 10 "Housing to ambient, car at rest";
  parameter Real G_ambient_speed(unit="W.s/(K.m)", min=0) = 1 "Housing to ambient conductance growth with the vehicle speed";
  input Real clutch_speed(unit="rad/s") "Speed of the clutch housing (drives the air in the bell)";
  input Real vehicle_speed(unit="m/s") "Vehicle speed (drives the air flow around the housing)";
  HeatCapacitor facing1(C=C_facing, T_start=T_ambient) "CL1 facing";
  HeatCapacitor facing2(C=C_facing, T_start=T_ambient) "CL2 facing";
  HeatCapacitor pressurePlate1(C=C_pressurePlate, T_start=T_ambient) "CL1 pressure plate";
  HeatCapacitor pressurePlate2(C=C_pressurePlate, T_start=T_ambient) "CL2 pressure plate";
  HeatCapacitor centrePlate(C=C_centrePlate, T_start=T_ambient) "Centre plate";
  HeatCapacitor housing(C=C_housing, T_start=T_ambient) "Housing";
  ThermalConductor facing1ToPressurePlate(G=G_facing) "CL1 facing into its pressure plate";
  ThermalConductor facing1ToCentrePlate(G=G_facing) "CL1 facing into the centre plate";
  ThermalConductor facing2ToPressurePlate(G=G_facing) "CL2 facing into its pressure plate";
  ThermalConductor facing2ToCentrePlate(G=G_facing) "CL2 facing into the centre plate";
  Convection pressurePlate1ToHousing(G_0=G_plate_0, G_speed=G_plate_speed) "CL1 pressure plate to the housing";
  Convection pressurePlate2ToHousing(G_0=G_plate_0, G_speed=G_plate_speed) "CL2 pressure plate to the housing";
  Convection centrePlateToHousing(G_0=G_plate_0, G_speed=G_plate_speed) "Centre plate to the housing";
  Convection housingToAmbient(G_0=G_ambient_0, G_speed=G_ambient_speed) "Housing to ambient";
  FixedTemperature ambient(T=T_ambient) "Ambient";
  Units.Energy stored_heat "Heat stored above ambient";
  Units.HeatFlowRate heat_to_ambient_rate "Heat flow rate to ambient";
equation
  pressurePlate1ToHousing.speed = clutch_speed;
  pressurePlate2ToHousing.speed = clutch_speed;
  centrePlateToHousing.speed = clutch_speed;
  housingToAmbient.speed = vehicle_speed;
  connect(port_clutch1, facing1.port);
  connect(port_clutch2, facing2.port);
  connect(facing1.port, facing1ToPressurePlate.port_a);
  connect(facing1ToPressurePlate.port_b, pressurePlate1.port);
  connect(facing1.port, facing1ToCentrePlate.port_a);
  connect(facing1ToCentrePlate.port_b, centrePlate.port);
  connect(facing2.port, facing2ToPressurePlate.port_a);
  connect(facing2ToPressurePlate.port_b, pressurePlate2.port);
  connect(facing2.port, facing2ToCentrePlate.port_a);
  connect(facing2ToCentrePlate.port_b, centrePlate.port);
  connect(pressurePlate1.port, pressurePlate1ToHousing.port_a);
  connect(pressurePlate1ToHousing.port_b, housing.port);
  connect(pressurePlate2.port, pressurePlate2ToHousing.port_a);
  connect(pressurePlate2ToHousing.port_b, housing.port);
  connect(centrePlate.port, centrePlateToHousing.port_a);
  connect(centrePlateToHousing.port_b, housing.port);
  connect(housing.port, housingToAmbient.port_a);
  connect(housingToAmbient.port_b, ambient.port);
  stored_heat = C_facing*(facing1.T + facing2.T - 2*T_ambient) + C_pressurePlate*(pressurePlate1.T + pressurePlate2.T - 2*T_ambient)
    + C_centrePlate*(centrePlate.T - T_ambient) + C_housing*(housing.T - T_ambient);
  heat_to_ambient_rate = housingToAmbient.Q_flow;
  annotation(Documentation(info="<html><p>The heat paths of a dry dual clutch. Each clutch's friction interface (a thin
facing layer) takes its dissipated power and conducts it into the two plates it touches: its
pressure plate and the centre plate the two clutches share. The plates lose heat to the housing
through the air in the bell (convection that grows with the clutch speed), and the housing to
ambient (convection that grows with the vehicle speed). The facing temperatures are what the
clutches' friction coefficients depend on; the heat stored in every capacitor and the heat to
ambient close the energy account.</p><p>Heat capacities are those of the parts' masses (cast iron
plates, an aluminium housing); the conductances are set so that a hard launch heats a facing by a
few tens of kelvin and a hill hold on the clutch by hundreds over a minute, as dry DCTs do
(the vehicle file gives the reasoning).</p></html>"));
end DualClutchHousing;
