within DCT.Components;
model Synchronizer "Gear synchronizer: cone friction until synchronous, then the dog teeth lock"
  extends Interfaces.PartialFriction(phi_breakaway=2e-3);
  parameter Units.Torque tau_cone(min=0) = 60 "Cone torque capacity while synchronizing";
  parameter Units.Torque tau_dog(min=0) = 5000 "Holding capacity of the engaged dog teeth";
  parameter Units.AngularVelocity w_dog(min=1e-6) = 1 "Slip speed below which the sleeve can enter the dog teeth";
  parameter Units.Time t_dog(min=1e-6) = 0.01 "Time the sleeve takes to pass through the dog teeth";
  input Real engaged "1 when the gear is selected, 0 in neutral";
  Real dog(start=0) "Dog teeth engagement, 0 (cone only) to 1 (locked)";
  Real dog_target "Where the sleeve is heading: 1 once synchronous, held while half engaged";
equation
  // The sleeve enters the teeth only near synchronism and, once half way in, stays in
  // until the gear is deselected (hysteresis without events).
  dog_target = noEvent(if engaged > 0.5 and (abs(slip_speed) < w_dog or dog > 0.5) then 1 else 0);
  t_dog*der(dog) = dog_target - dog;
  tau_capacity = noEvent(if engaged > 0.5 then tau_cone + (tau_dog - tau_cone)*dog else 0);
end Synchronizer;
