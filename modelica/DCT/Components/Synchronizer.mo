within DCT.Components;
model Synchronizer "Gear synchronizer: cone friction while synchronizing, dog teeth once synchronized"
  extends Interfaces.PartialFriction(phi_breakaway=2e-3);
  parameter Units.Torque tau_cone(min=0) = 150 "Cone torque capacity while synchronizing";
  parameter Units.Torque tau_dog(min=0) = 5000 "Holding capacity of the engaged dog teeth";
  parameter Units.AngularVelocity w_dog(min=1e-6) = 1 "Slip speed below which the dog teeth take over from the cone";
  input Real engaged "1 when the gear is selected, 0 in neutral";
equation
  // The capacity blends from cone to dog teeth as the slip falls below w_dog (continuous).
  tau_capacity = noEvent(if engaged > 0.5 then tau_cone + (tau_dog - tau_cone)*max(0, 1 - abs(slip_speed)/w_dog) else 0);
end Synchronizer;
