within DCT.Examples;
model ClutchLockup "Two free inertias joined by a clutch of constant capacity: slip, then lock"
  parameter Units.Torque tau_capacity = 50 "Clutch torque capacity";
  Components.Inertia driving(J=0.25, w(start=200)) "Driving inertia";
  Components.Inertia driven(J=0.75, w(start=0)) "Driven inertia";
  Components.Clutch clutch(friction(values=fill(0.3, 6, 4))) "Clutch between the two, constant friction coefficient";
  Thermal.FixedTemperature ambient "Heat sink at ambient temperature";
  output Units.AngularVelocity slip_speed "Clutch slip speed";
  output Units.Torque clutch_torque "Transmitted torque";
  output Units.AngularVelocity driving_speed "Speed of the driving inertia";
  output Units.AngularVelocity driven_speed "Speed of the driven inertia";
equation
  clutch.tau_capacity_command = tau_capacity;
  connect(driving.flange_b, clutch.flange_a);
  connect(clutch.flange_b, driven.flange_a);
  connect(clutch.heatPort, ambient.port);
  slip_speed = clutch.slip_speed;
  clutch_torque = clutch.tau;
  driving_speed = driving.w;
  driven_speed = driven.w;
  annotation(Documentation(info="<html><p>Two free inertias joined by a clutch of constant capacity and constant friction
coefficient: the clutch slips, the driving inertia decelerates and the driven one accelerates at
tau/J each, and they lock at the common speed of their momentum, (J_a w_a + J_b w_b)/(J_a + J_b),
after which the clutch transmits no torque (the paper's Eq. (9), stuck).</p></html>"));
end ClutchLockup;
