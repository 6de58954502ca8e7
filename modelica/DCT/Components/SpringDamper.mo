within DCT.Components;
model SpringDamper "Linear rotational spring and damper in parallel"
  extends Interfaces.PartialCompliant;
  parameter Units.RotationalSpringConstant c(min=0) = 1e3 "Torsional stiffness";
  parameter Units.RotationalDampingConstant d(min=0) = 1 "Torsional damping";
  Units.Power loss_power "Power dissipated by the damper";
  Units.Energy stored_energy "Elastic energy stored in the spring";
equation
  tau = c*phi_rel + d*w_rel;
  loss_power = d*w_rel*w_rel;
  stored_energy = 0.5*c*phi_rel*phi_rel;
  annotation(Documentation(info="<html><p>A linear torsional spring and damper in parallel: tau = c * phi_rel + d * w_rel
(the paper's Eqs. (6) and (7) for the input shaft with the clutch damper and the half shafts). It
reports the damper's dissipated power and the spring's stored energy.</p></html>"));
end SpringDamper;
