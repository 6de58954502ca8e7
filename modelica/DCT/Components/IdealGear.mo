within DCT.Components;
model IdealGear "Massless, lossless gear pair: flange_a.w = ratio*flange_b.w"
  extends Interfaces.PartialTwoFlanges;
  parameter Units.Ratio ratio = 1 "Speed ratio flange_a/flange_b (negative reverses)";
equation
  flange_a.w = ratio*flange_b.w;
  flange_b.tau = -ratio*flange_a.tau;
end IdealGear;
