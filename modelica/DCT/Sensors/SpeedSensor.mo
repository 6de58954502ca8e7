within DCT.Sensors;
model SpeedSensor "Ideal absolute speed sensor"
  Interfaces.Flange flange "Measured flange";
  output Units.AngularVelocity w "Measured angular velocity";
equation
  flange.tau = 0;
  w = flange.w;
  annotation(Documentation(info="<html><p>An ideal absolute speed sensor: it outputs the flange's speed and takes no torque.</p></html>"));
end SpeedSensor;
