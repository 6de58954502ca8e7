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
  annotation(Documentation(info="<html><p>A compliance between two flanges that carries its own relative twist
<code>phi_rel</code> as a state (der(phi_rel) = w_rel), so a shaft's twist is independent of any
absolute angle; the extending class sets the torque from the twist and the relative speed. The
paper's input and output shafts, Eqs. (6) and (7), extend it.</p></html>"));
end PartialCompliant;
