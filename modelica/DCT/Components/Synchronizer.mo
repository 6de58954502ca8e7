within DCT.Components;
model Synchronizer "Gear synchronizer: cone friction until synchronous, then the dog teeth lock"
  // bristle nominal 3e-3, coarser than the other friction elements' 1e-3: locked, the bristles
  // carry the gear's torque against the dog teeth's 5000 N.m, and a finer nominal would make the
  // integrator resolve their relaxation after every clutch command; 3e-3 still resolves the
  // torque to under a mN.m, a coarser one lets the result depend on the communication step
  extends Interfaces.PartialFriction(phi_breakaway=2e-3, bristle(nominal=3e-3));
  parameter Units.Torque tau_cone(min=0) = 60 "Cone torque capacity while synchronizing";
  parameter Units.Torque tau_dog(min=0) = 5000 "Holding capacity of the engaged dog teeth";
  parameter Units.AngularVelocity w_dog(min=1e-6) = 1 "Slip speed below which the sleeve can enter the dog teeth";
  parameter Units.Time t_dog(min=1e-6) = 0.01 "Time the sleeve takes to pass through the dog teeth";
  input Real engaged "1 when the gear is selected, 0 in neutral";
  // nominal: an error in dog is multiplied by tau_dog in the torque, so it is held to 1e-4 of
  // the tolerance of a unit-scaled state (5000 N.m * 1e-8 = 5e-5 N.m)
  Real dog(start=0, nominal=1e-4) "Dog teeth engagement, 0 (cone only) to 1 (locked)";
  Real dog_target "Where the sleeve is heading: 1 once synchronous, held while half engaged";
protected
  Real slip_ratio "Slip speed in units of w_dog, clipped to [0, 1]";
  Real synchronous "1 at synchronism, 0 at w_dog and beyond (smooth step)";
  Real latched "1 once the sleeve is three quarters in, 0 below a quarter (smooth step)";
equation
  // The sleeve enters the teeth only near synchronism and, once well in, stays in until the
  // gear is deselected (hysteresis without events). Both conditions are smooth steps, so the
  // law has no switch inside an integration step: the engagement is resolved by the
  // integrator's error control, the same whatever the communication step or time arithmetic.
  slip_ratio = noEvent(min(1, sqrt(slip_speed*slip_speed + w_smooth*w_smooth)/w_dog));
  synchronous = 1 - slip_ratio*slip_ratio*(3 - 2*slip_ratio);
  latched = noEvent(if dog <= 0.25 then 0 else if dog >= 0.75 then 1 else (2*dog - 0.5)^2*(3 - 2*(2*dog - 0.5)));
  dog_target = noEvent(if engaged > 0.5 then 1 - (1 - synchronous)*(1 - latched) else 0);
  t_dog*der(dog) = dog_target - dog;
  tau_capacity = noEvent(if engaged > 0.5 then tau_cone + (tau_dog - tau_cone)*dog else 0);
  annotation(Documentation(info="<html><p>A gear synchronizer and its dog clutch. While its gear is selected
(<code>engaged</code> = 1) the cone brakes the shaft towards synchronism with the capacity
<code>tau_cone</code>; near synchronism (slip below <code>w_dog</code>) the sleeve passes into the dog
teeth over <code>t_dog</code> and the capacity rises to the teeth's <code>tau_dog</code>: the gear is
locked. Once three quarters in, the sleeve stays in until the gear is deselected (a hysteresis made
of smooth steps, no events), and in neutral the capacity is zero. The torque follows the event-free
friction of <code>Interfaces.PartialFriction</code>, so the cone's slip and the engagement are
resolved by the integrator's error control, the same whatever the communication step.</p>
<p>The paper treats a synchronizer as a switch that joins the shaft to its gear at synchronism; this
one has the cone's braking and the sleeve's travel, so a preselection with a speed difference costs
the energy the cone dissipates.</p></html>"));
end Synchronizer;
