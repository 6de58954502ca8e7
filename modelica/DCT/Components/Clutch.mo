within DCT.Components;
model Clutch "Dry friction clutch: capacity commanded at the reference friction coefficient, delivered with mu(T, slip)"
  extends Interfaces.PartialFriction;
  Interfaces.HeatPort heatPort "Friction interface: the dissipated power leaves the clutch here";
  parameter Real mu_ref(min=1e-6) = 0.3 "Friction coefficient the capacity command refers to";
  parameter Units.Torque tau_capacity_max(min=0) = 600 "Actuator limit of the commanded capacity";
  // Dry organic facing (see scenarios/vehicles/focus.toml): mu rises slightly with the slip
  // speed (no judder) and fades above 250 degC.
  Tables.Table2D friction(knots_1={293.15, 373.15, 473.15, 523.15, 573.15, 623.15}, knots_2={0, 10, 50, 200},
    values={{0.290, 0.300, 0.305, 0.310}, {0.290, 0.300, 0.305, 0.310}, {0.284, 0.294, 0.299, 0.304},
      {0.270, 0.279, 0.284, 0.288}, {0.232, 0.240, 0.244, 0.248}, {0.189, 0.195, 0.198, 0.202}})
    "Friction coefficient against interface temperature (K) and slip speed (rad/s)";
  input Units.Torque tau_capacity_command "Commanded torque capacity at mu_ref (values below zero act as zero)";
  Real mu "Friction coefficient now";
  Units.Temperature T "Friction interface temperature";
equation
  T = heatPort.T;
  friction.u1 = T;
  friction.u2 = sqrt(slip_speed*slip_speed + w_smooth*w_smooth);
  mu = friction.y;
  tau_capacity = noEvent(min(max(tau_capacity_command, 0), tau_capacity_max))*mu/mu_ref;
  heatPort.Q_flow = -loss_power;
  annotation(Documentation(info="<html><p>A dry friction clutch. The controller commands a torque capacity at the reference
friction coefficient <code>mu_ref</code>; the clutch delivers it at the friction coefficient of its
facing now, mu(T, slip) from the <code>friction</code> table against the interface temperature and
the slip speed: tau_capacity = clip(command, 0, tau_capacity_max) * mu / mu_ref (the clamp force the
actuator sets is what the command stands for). The torque follows
<code>Interfaces.PartialFriction</code>: the paper's Eq. (9), stuck (the torque the rest of the
driveline needs) or slipping (the capacity with the sign of the slip), without events. The
dissipated power leaves through <code>heatPort</code> into the thermal network.</p>
<p>The default facing is a dry organic one: mu rises slightly with the slip speed (no judder) and
fades above 250 degC, as dry DCT facings do (see the vehicle file for the sources of the table).</p></html>"));
end Clutch;
