within DCT.Components;
model Inertia "Rigid rotating inertia"
  extends Interfaces.PartialTwoFlanges;
  parameter Units.Inertia J(min=0) = 1 "Moment of inertia";
  Units.AngularVelocity w(start=0) "Angular velocity";
  Units.Energy kinetic_energy "Kinetic energy";
equation
  flange_a.w = w;
  flange_b.w = w;
  J*der(w) = flange_a.tau + flange_b.tau;
  kinetic_energy = 0.5*J*w*w;
  annotation(Documentation(info="<html><p>A rigid rotating inertia: J * der(w) is the sum of the torques at its two flanges,
which turn with it; it reports its kinetic energy 0.5 J w^2 for the energy account.</p></html>"));
end Inertia;
