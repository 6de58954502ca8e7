within DCT.Sensors;
model TorqueSensor "Ideal torque sensor: torque passed from flange_a to flange_b"
  extends Interfaces.PartialTwoFlanges;
  output Units.Torque tau "Measured torque";
equation
  flange_a.w = flange_b.w;
  flange_a.tau + flange_b.tau = 0;
  tau = flange_a.tau;
  annotation(Documentation(info="<html><p>An ideal torque sensor between two flanges that turn together: it outputs the torque
passed from flange_a to flange_b.</p></html>"));
end TorqueSensor;
