within DCT.Sources;
model Torque "External torque acting on a flange (positive accelerates it)"
  Interfaces.Flange flange "Flange the torque acts on";
  input Units.Torque tau "Applied torque";
equation
  flange.tau = -tau;
  annotation(Documentation(info="<html><p>An external torque acting on a flange, positive in the direction of positive speed.</p></html>"));
end Torque;
