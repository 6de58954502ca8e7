within DCT.Sensors;
model SpeedSensor "Ideal absolute speed sensor"
  Interfaces.Flange flange "Measured flange";
  output Units.AngularVelocity w "Measured angular velocity";
equation
  flange.tau = 0;
  w = flange.w;
end SpeedSensor;
