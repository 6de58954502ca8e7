within DCT.Examples;
model CoastDown "Vehicle coasting from speed against rolling resistance and aero drag"
  Vehicle.Vehicle vehicle(w(start=100)) "Vehicle (Table 1 data)";
  Sources.Torque axle "Axle torque (zero: coasting)";
  output Units.Velocity speed "Vehicle speed";
equation
  axle.tau = 0;
  vehicle.grade = 0;
  connect(axle.flange, vehicle.flange_a);
  speed = vehicle.v;
end CoastDown;
