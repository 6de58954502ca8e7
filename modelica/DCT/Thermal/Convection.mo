within DCT.Thermal;
model Convection "Convective heat transfer whose conductance grows with a speed (rotation or air flow)"
  extends Interfaces.PartialTwoHeatPorts;
  parameter Units.ThermalConductance G_0 = 1 "Conductance at zero speed (natural convection)";
  parameter Real G_speed(unit="W.s/(K.rad)", min=0) = 0 "Conductance growth per unit of |speed| (forced convection)";
  input Real speed "Speed that drives the convection (rad/s or m/s, matching G_speed)";
  Units.ThermalConductance G "Conductance now";
equation
  G = G_0 + G_speed*noEvent(abs(speed));
  Q_flow = G*dT;
  annotation(Documentation(info="<html><p>Convective heat transfer whose conductance grows with a speed (the clutch's rotation in
the bell, the air flow past the housing): Q_flow = (G_0 + G_speed |speed|) dT, natural convection at
rest plus a forced part.</p></html>"));
end Convection;
