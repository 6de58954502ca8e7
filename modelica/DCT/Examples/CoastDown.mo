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
  annotation(Documentation(info="<html><p>A vehicle with the paper's Table 1 data coasting from speed with no axle torque on a
level road: it slows under rolling resistance and aerodynamic drag (the paper's Eq. (8)).</p></html>"));
end CoastDown;
