within DCT.Interfaces;
partial model PartialCompliant "Compliant connection that carries its own relative angle"
  extends PartialTwoFlanges;
  Units.Angle phi_rel(start=0) "Relative twist flange_b - flange_a";
  Units.AngularVelocity w_rel "Relative speed flange_b - flange_a";
  Units.Torque tau "Torque transmitted from flange_a to flange_b";
equation
  w_rel = flange_b.w - flange_a.w;
  der(phi_rel) = w_rel;
  flange_b.tau = tau;
  flange_a.tau = -tau;
end PartialCompliant;
