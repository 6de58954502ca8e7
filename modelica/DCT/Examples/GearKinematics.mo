within DCT.Examples;
model GearKinematics "Torque through an ideal gear into an inertia: speed ratio and torque ratio"
  input Units.Torque tau_in(start=10) "Torque applied to the gear input";
  Sources.Torque source "Input torque";
  Components.IdealGear gear(ratio=3.5) "Gear pair";
  Components.Inertia load(J=2, w(start=0)) "Load inertia";
  Sensors.TorqueSensor torqueSensor "Torque into the load";
  Sensors.SpeedSensor speedSensor "Speed of the load";
  output Units.AngularVelocity input_speed "Gear input speed";
  output Units.AngularVelocity output_speed "Gear output speed";
  output Units.Torque output_torque "Torque delivered by the gear";
equation
  source.tau = tau_in;
  connect(source.flange, gear.flange_a);
  connect(gear.flange_b, torqueSensor.flange_a);
  connect(torqueSensor.flange_b, load.flange_a);
  connect(load.flange_b, speedSensor.flange);
  input_speed = gear.flange_a.w;
  output_speed = speedSensor.w;
  output_torque = torqueSensor.tau;
  annotation(Documentation(info="<html><p>A constant torque through an ideal gear into an inertia: the output speed is the
input speed over the ratio and the output torque the input torque times the ratio, the load
accelerating at ratio * tau_in / J.</p></html>"));
end GearKinematics;
