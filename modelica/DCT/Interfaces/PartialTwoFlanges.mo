within DCT.Interfaces;
partial model PartialTwoFlanges "Component with a driving flange_a and a driven flange_b"
  Flange flange_a "Driving side flange";
  Flange flange_b "Driven side flange";
end PartialTwoFlanges;
