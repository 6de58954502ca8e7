within DCT.Interfaces;
partial model PartialTwoFlanges "Component with a driving flange_a and a driven flange_b"
  Flange flange_a "Driving side flange";
  Flange flange_b "Driven side flange";
  annotation(Documentation(info="<html><p>A component with a driving flange <code>flange_a</code> and a driven
flange <code>flange_b</code>; the extending class relates their speeds and torques.</p></html>"));
end PartialTwoFlanges;
