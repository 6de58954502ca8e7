within DCT.Sources;
model Engine "Engine output assembly: inertia, torque map Te(w, throttle) and idle governor"
  Interfaces.Flange flange_b "Crankshaft output flange";
  parameter Units.Inertia J(min=0) = 0.2 "Inertia of the engine output assembly";
  // Full-load curve: eight knots, piecewise linear; constant outside the first and last knot.
  parameter Units.AngularVelocity w_1 = 83.78 "Full-load curve knot 1 speed (800 rpm)";
  parameter Units.AngularVelocity w_2 = 157.08 "Full-load curve knot 2 speed (1500 rpm)";
  parameter Units.AngularVelocity w_3 = 261.80 "Full-load curve knot 3 speed (2500 rpm)";
  parameter Units.AngularVelocity w_4 = 366.52 "Full-load curve knot 4 speed (3500 rpm)";
  parameter Units.AngularVelocity w_5 = 471.24 "Full-load curve knot 5 speed (4500 rpm)";
  parameter Units.AngularVelocity w_6 = 575.96 "Full-load curve knot 6 speed (5500 rpm)";
  parameter Units.AngularVelocity w_7 = 680.68 "Full-load curve knot 7 speed (6500 rpm)";
  parameter Units.AngularVelocity w_8 = 733.04 "Full-load curve knot 8 speed (7000 rpm)";
  parameter Units.Torque T_1 = 115 "Full-load torque at knot 1";
  parameter Units.Torque T_2 = 150 "Full-load torque at knot 2";
  parameter Units.Torque T_3 = 168 "Full-load torque at knot 3";
  parameter Units.Torque T_4 = 178 "Full-load torque at knot 4";
  parameter Units.Torque T_5 = 185 "Full-load torque at knot 5";
  parameter Units.Torque T_6 = 178 "Full-load torque at knot 6";
  parameter Units.Torque T_7 = 160 "Full-load torque at knot 7";
  parameter Units.Torque T_8 = 130 "Full-load torque at knot 8";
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
  tau_full = noEvent(if w < w_1 then T_1
    elseif w < w_2 then T_1 + (T_2 - T_1)*(w - w_1)/(w_2 - w_1)
    elseif w < w_3 then T_2 + (T_3 - T_2)*(w - w_2)/(w_3 - w_2)
    elseif w < w_4 then T_3 + (T_4 - T_3)*(w - w_3)/(w_4 - w_3)
    elseif w < w_5 then T_4 + (T_5 - T_4)*(w - w_4)/(w_5 - w_4)
    elseif w < w_6 then T_5 + (T_6 - T_5)*(w - w_5)/(w_6 - w_5)
    elseif w < w_7 then T_6 + (T_7 - T_6)*(w - w_6)/(w_7 - w_6)
    elseif w < w_8 then T_7 + (T_8 - T_7)*(w - w_7)/(w_8 - w_7)
    else T_8);
  tau_closed = -(T_drag_0 + T_drag_slope*noEvent(abs(w)));
  tau_idle = noEvent(min(max(k_idle*(w_idle - w), 0), T_idle_max));
  tau = throttle_used*tau_full + (1 - throttle_used)*tau_closed + tau_idle;
  J*der(w) = tau + flange_b.tau;
  flange_b.w = w;
  power = tau*w;
  kinetic_energy = 0.5*J*w*w;
end Engine;
