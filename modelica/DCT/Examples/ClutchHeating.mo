within DCT.Examples;
model ClutchHeating "A clutch of constant command between two inertias, its heat into the dual clutch's thermal network"
  parameter Units.Inertia J_driving(min=1e-9) = 0.25 "Driving inertia";
  parameter Units.Inertia J_driven(min=1e-9) = 0.75 "Driven inertia";
  parameter Units.AngularVelocity w_start = 200 "Driving speed at the start (the driven side is at rest)";
  parameter Units.Torque tau_capacity = 50 "Commanded clutch capacity";
  Components.Inertia driving(J=J_driving, w(start=w_start)) "Driving inertia";
  Components.Inertia driven(J=J_driven, w(start=0)) "Driven inertia";
  Components.Clutch clutch "CL1";
  Thermal.DualClutchHousing housing "Thermal network of both clutches (CL2 idle)";
  output Units.Torque clutch_torque "Transmitted torque";
  output Units.AngularVelocity slip_speed "Clutch slip speed";
  output Units.Temperature facing_temperature "CL1 facing temperature";
  output Units.Energy clutch_loss(start=0) "Energy dissipated by the clutch";
  output Units.Energy heat_stored "Heat held above ambient";
  output Units.Energy heat_to_ambient(start=0) "Heat given off to ambient";
  output Real mu "Friction coefficient";
equation
  clutch.tau_capacity_command = tau_capacity;
  housing.clutch_speed = 0;
  housing.vehicle_speed = 0;
  connect(driving.flange_b, clutch.flange_a);
  connect(clutch.flange_b, driven.flange_a);
  connect(clutch.heatPort, housing.port_clutch1);
  clutch_torque = clutch.tau;
  slip_speed = clutch.slip_speed;
  facing_temperature = clutch.T;
  der(clutch_loss) = clutch.loss_power;
  heat_stored = housing.stored_heat;
  der(heat_to_ambient) = housing.heat_to_ambient_rate;
  mu = clutch.mu;
  annotation(Documentation(info="<html><p>A clutch of constant command between two inertias, its dissipated power into the
dual clutch's thermal network (CL2 idle): the facing temperature rises while the clutch slips and
the heat then spreads into the plates and the housing. The clutch loss integrated here equals the
kinetic energy lost by the inertias, and the heat stored in the network plus the heat to ambient
equals the clutch loss.</p></html>"));
end ClutchHeating;
