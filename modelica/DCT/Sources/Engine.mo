within DCT.Sources;
model Engine "Engine output assembly: inertia, torque map Te(w, throttle) and idle governor"
  Interfaces.Flange flange_b "Crankshaft output flange";
  parameter Units.Inertia J(min=0) = 0.2 "Inertia of the engine output assembly";
  // Full-load curve of a representative 2.0 L naturally aspirated petrol engine (see
  // scenarios/vehicles/focus.toml): 800, 1500, 2500, 3500, 4500, 5500, 6500, 7000 rpm.
  Tables.Table1D fullLoad(knots={83.78, 157.08, 261.80, 366.52, 471.24, 575.96, 680.68, 733.04},
    values={115, 150, 168, 178, 185, 178, 160, 130}) "Full-load torque (N.m) against engine speed (rad/s)";
  parameter Units.Torque T_drag_0(min=0) = 8 "Closed-throttle drag torque at zero speed";
  parameter Units.TorquePerSpeed T_drag_slope(min=0) = 0.025 "Closed-throttle drag torque growth with speed";
  parameter Units.AngularVelocity w_idle(min=0) = 83.78 "Idle speed target of the governor (800 rpm)";
  parameter Units.TorquePerSpeed k_idle(min=0) = 5 "Idle governor proportional gain";
  parameter Units.Torque T_idle_max(min=0) = 60 "Idle governor torque limit";
  input Real throttle "Throttle opening 0..1";
  Units.AngularVelocity w(start=83.78) "Engine speed";
  Units.Torque tau_full "Full-load torque at the current speed";
  Units.Torque tau_closed "Closed-throttle torque at the current speed";
  Units.Torque tau_idle "Idle governor torque";
  Units.Torque tau "Net engine torque (map plus governor)";
  Real throttle_used "Throttle limited to 0..1";
  Units.Power power "Engine power";
  Units.Energy kinetic_energy "Kinetic energy of the engine inertia";
equation
  throttle_used = noEvent(min(max(throttle, 0), 1));
  fullLoad.u = w;
  tau_full = fullLoad.y;
  tau_closed = -(T_drag_0 + T_drag_slope*noEvent(abs(w)));
  tau_idle = noEvent(min(max(k_idle*(w_idle - w), 0), T_idle_max));
  tau = throttle_used*tau_full + (1 - throttle_used)*tau_closed + tau_idle;
  J*der(w) = tau + flange_b.tau;
  flange_b.w = w;
  power = tau*w;
  kinetic_energy = 0.5*J*w*w;
end Engine;
