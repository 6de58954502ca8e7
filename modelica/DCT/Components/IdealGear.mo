within DCT.Components;
model IdealGear "Massless, lossless gear pair: flange_a.w = ratio*flange_b.w"
  extends Interfaces.PartialTwoFlanges;
  parameter Units.Ratio ratio = 1 "Speed ratio flange_a/flange_b (negative reverses)";
equation
  flange_a.w = ratio*flange_b.w;
  flange_b.tau = -ratio*flange_a.tau;
  annotation(Documentation(info="<html><p>A massless, lossless gear pair: flange_a.w = ratio * flange_b.w and the torques in the
inverse ratio (power is conserved). A negative ratio reverses. The gear pairs and final drives of
the paper's Fig. 2 are of this kind; their inertias sit on the shafts.</p></html>"));
end IdealGear;
