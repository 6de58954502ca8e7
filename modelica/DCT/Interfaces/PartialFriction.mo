within DCT.Interfaces;
partial model PartialFriction "Event-free bristle (LuGre-type) friction between two flanges"
  extends PartialTwoFlanges;
  parameter Units.Angle phi_breakaway(min=1e-9) = 1e-3 "Slip angle over which the bristles take up the full capacity";
  parameter Units.Time t_damping(min=0) = 1e-3 "Bristle damping time constant while stuck";
  parameter Units.AngularVelocity w_damping(min=1e-9) = 1 "Slip speed above which the bristle damping fades out";
  parameter Units.AngularVelocity w_smooth(min=1e-12) = 1e-3 "Slip speed below which |slip| is rounded off (keeps the Jacobian continuous)";
  Units.Torque tau_capacity "Friction torque capacity in use (>= 0), set by the extending class";
  Units.AngularVelocity slip_speed "Slip speed flange_a - flange_b";
  Units.AngularVelocity w_stick "Part of the slip speed taken up by the bristles";
  Real bristle(start=0, nominal=1e-3) "Normalised bristle deflection: |.| < 1 while stuck, +-1 while slipping";
  Units.Torque tau "Torque transmitted from flange_a to flange_b";
  Units.Power loss_power "Power taken out of the mechanics (friction heat; the bristles' elastic energy, at most 0.5*tau_capacity*phi_breakaway, is counted with it)";
equation
  slip_speed = flange_a.w - flange_b.w;
  // LuGre bristle law normalised by the capacity: elastic (true stiction, stiffness
  // tau_capacity/phi_breakaway) while stuck, the full capacity (kinetic friction) while
  // slipping; continuous, so no events, and exactly zero torque at zero capacity.
  w_stick = slip_speed - slip_speed*slip_speed/sqrt(slip_speed*slip_speed + w_smooth*w_smooth)*bristle;
  phi_breakaway*der(bristle) = w_stick;
  // The damping acts only near stiction, and the torque never exceeds the capacity: a dry
  // clutch cannot transmit more than P*C*mu, however fast the bristles move.
  tau = tau_capacity*noEvent(max(-1, min(1, bristle + t_damping*w_stick/phi_breakaway*w_damping^2/(w_damping^2 + slip_speed^2))));
  flange_a.tau = tau;
  flange_b.tau = -tau;
  // all the power into the element leaves the mechanics here: counting the bristles' energy as
  // stored would miss the work a changing capacity does on them (a synchronizer's dog teeth
  // engaging, a clutch command) and leave the energy account open by a joule per engagement
  loss_power = tau*slip_speed;
  annotation(Documentation(info="<html><p>Friction between two flanges without events. A normalised bristle
deflection <code>bristle</code> follows the slip: phi_breakaway * der(bristle) = slip - |slip| *
bristle (smoothed near zero by <code>w_smooth</code>), so it is elastic while stuck (stiffness
tau_capacity/phi_breakaway, true stiction) and saturates at +-1 while slipping, where the torque is
the full capacity (kinetic friction, the paper's Eq. (9) for a slipping clutch). A damping term
acts near stiction only, and the torque never exceeds the capacity. The extending class sets the
capacity <code>tau_capacity</code>.</p>
<p>All the power into the element, tau*slip, is counted as loss (the bristles' elastic energy, at
most half the capacity times the breakaway angle, with it), so the energy account of a model closes
however the capacity changes. Reference: Canudas de Wit et al. (1995), a new model for control of
systems with friction, IEEE TAC 40(3) (the LuGre model this is a normalised form of).</p></html>"));
end PartialFriction;
