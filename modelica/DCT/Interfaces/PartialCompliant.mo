within DCT.Interfaces;
partial model PartialCompliant "Compliant connection that carries its own relative angle"
  extends PartialTwoFlanges;
  Units.Angle phi_rel(start=0, nominal=1e-4) "Relative twist flange_a - flange_b (as in Eqs. (6) and (7))";
  Units.AngularVelocity w_rel "Relative speed flange_a - flange_b";
  Units.Torque tau "Torque transmitted from flange_a to flange_b";
equation
  w_rel = flange_a.w - flange_b.w;
  der(phi_rel) = w_rel;
  flange_a.tau = tau;
  flange_b.tau = -tau;
end PartialCompliant;
