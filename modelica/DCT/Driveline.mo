within DCT;
model Driveline "Dry dual clutch transmission driveline after Liu et al. (2009), Fig. 2, Table 1 data"
  // Inertias (not given in the paper; see scenarios/vehicles/focus.toml for the reasoning)
  parameter Units.Inertia Ie(min=0) = 0.2 "Engine output assembly inertia";
  parameter Units.Inertia I1(min=0) = 0.06 "Clutch input side inertia (dual clutch housing)";
  parameter Units.Inertia I2(min=0) = 0.012 "Hollow (even) input shaft inertia with its gears";
  parameter Units.Inertia I3(min=0) = 0.015 "Solid (odd) input shaft inertia with its gears";
  parameter Units.Inertia I4(min=0) = 0.02 "Transfer shaft 1 inertia (final drive ia1 pinion shaft)";
  parameter Units.Inertia I5(min=0) = 0.02 "Transfer shaft 2 inertia (final drive ia2 pinion shaft)";
  parameter Units.Inertia I6(min=0) = 0.1 "Output shaft inertia (differential and ring gear)";
  parameter Units.RotationalSpringConstant ki(min=0) = 2000 "Input shaft (clutch damper) stiffness";
  parameter Units.RotationalDampingConstant ci(min=0) = 5 "Input shaft (clutch damper) damping";
  parameter Units.RotationalSpringConstant ko(min=0) = 10000 "Output (half) shaft stiffness";
  parameter Units.RotationalDampingConstant co(min=0) = 150 "Output (half) shaft damping";
  parameter Units.Ratio i1 = 3.917 "1st gear ratio";
  parameter Units.Ratio i2 = 2.429 "2nd gear ratio";
  parameter Units.Ratio i3 = 1.436 "3rd gear ratio";
  parameter Units.Ratio i4 = 1.021 "4th gear ratio";
  parameter Units.Ratio i5 = 0.848 "5th gear ratio";
  parameter Units.Ratio i6 = 0.667 "6th gear ratio";
  parameter Units.Ratio iR = 3.292 "Reverse gear ratio (through the 6th output gear as idler)";
  parameter Units.Ratio ia1 = 3.762 "Final drive ratio of transfer shaft 1 (gears 1, 2, 5, 6, R)";
  parameter Units.Ratio ia2 = 4.158 "Final drive ratio of transfer shaft 2 (gears 3, 4)";

  input Real throttle(start=0) "Throttle opening 0..1";
  input Units.Torque clutch1_capacity(start=0) "CL1 (odd gears) torque capacity command";
  input Units.Torque clutch2_capacity(start=0) "CL2 (even gears) torque capacity command";
  input Real gear_odd(start=1) "Gear selected on the solid shaft: 0 neutral, 1, 3, 5, or -1 for reverse";
  input Real gear_even(start=0) "Gear selected on the hollow shaft: 0 neutral, 2, 4 or 6";
  input Real grade(start=0) "Road grade, rise over run";

  Sources.Engine engine(J=Ie) "Engine with torque map and idle governor";
  Components.SpringDamper inputShaft(c=ki, d=ci) "Input shaft spring-damper (ki, ci)";
  Components.Inertia clutchInput(J=I1, w(start=engine.w_idle)) "Clutch input side (I1), turning with the idling engine";
  Components.Clutch clutch1 "CL1, drives the solid shaft";
  Components.Clutch clutch2 "CL2, drives the hollow shaft";
  Components.Inertia solidShaft(J=I3) "Solid input shaft with odd gears (I3)";
  Components.Inertia hollowShaft(J=I2) "Hollow input shaft with even gears (I2)";
  Components.IdealGear gear1(ratio=i1) "1st gear mesh, to transfer shaft 1";
  Components.IdealGear gear3(ratio=i3) "3rd gear mesh, to transfer shaft 2";
  Components.IdealGear gear5(ratio=i5) "5th gear mesh, to transfer shaft 1";
  Components.IdealGear gearR(ratio=-iR) "Reverse gear mesh, to transfer shaft 1";
  Components.IdealGear gear2(ratio=i2) "2nd gear mesh, to transfer shaft 1";
  Components.IdealGear gear4(ratio=i4) "4th gear mesh, to transfer shaft 2";
  Components.IdealGear gear6(ratio=i6) "6th gear mesh, to transfer shaft 1";
  Components.Synchronizer sync1 "1st gear synchronizer";
  Components.Synchronizer sync3 "3rd gear synchronizer";
  Components.Synchronizer sync5 "5th gear synchronizer";
  Components.Synchronizer syncR "Reverse gear synchronizer";
  Components.Synchronizer sync2 "2nd gear synchronizer";
  Components.Synchronizer sync4 "4th gear synchronizer";
  Components.Synchronizer sync6 "6th gear synchronizer";
  Components.IdealGear finalDrive1(ratio=ia1) "Final drive of transfer shaft 1 (ia1)";
  Components.IdealGear finalDrive2(ratio=ia2) "Final drive of transfer shaft 2 (ia2)";
  // The transfer shafts are rigid pinions of the ring gear, so their inertias are lumped
  // onto the output shaft through the final drive ratios (as in Eqs. (15) and (32)).
  Components.Inertia outputShaft(J=I6 + I4*ia1*ia1 + I5*ia2*ia2) "Output shaft with ring gear and reflected transfer shafts (I6)";
  Components.SpringDamper halfShafts(c=ko, d=co) "Output shaft spring-damper (ko, co)";
  Vehicle.Vehicle vehicle "Vehicle and road load";

  output Units.AngularVelocity engine_speed "Engine speed we";
  output Units.Torque engine_torque "Engine torque Te";
  output Units.AngularVelocity clutch_input_speed "Clutch input side speed w1";
  output Units.AngularVelocity hollow_shaft_speed "Hollow shaft speed w2 (CL2 output)";
  output Units.AngularVelocity solid_shaft_speed "Solid shaft speed w3 (CL1 output)";
  output Units.AngularVelocity transfer1_speed "Transfer shaft 1 speed w4";
  output Units.AngularVelocity transfer2_speed "Transfer shaft 2 speed w5";
  output Units.AngularVelocity output_shaft_speed "Output shaft speed w6";
  output Units.AngularVelocity wheel_speed "Wheel speed ww";
  output Units.Velocity vehicle_speed "Vehicle speed";
  output Units.Acceleration vehicle_acceleration "Vehicle acceleration";
  output Units.Torque input_shaft_torque "Input shaft torque Tin";
  output Units.Torque output_shaft_torque "Output shaft torque To";
  output Units.Torque clutch1_torque "Torque transmitted by CL1";
  output Units.Torque clutch2_torque "Torque transmitted by CL2";
  output Units.AngularVelocity clutch1_slip_speed "CL1 slip speed w1 - w3";
  output Units.AngularVelocity clutch2_slip_speed "CL2 slip speed w1 - w2";
  output Units.AngularVelocity sync_odd_slip_speed "Slip speed of the synchronizer selected on the solid shaft";
  output Units.AngularVelocity sync_even_slip_speed "Slip speed of the synchronizer selected on the hollow shaft";
  output Units.Energy engine_work(start=0) "Work done by the engine torque";
  output Units.Energy clutch1_loss(start=0) "Energy dissipated in CL1";
  output Units.Energy clutch2_loss(start=0) "Energy dissipated in CL2";
  output Units.Energy sync_loss(start=0) "Energy dissipated in the synchronizers";
  output Units.Energy damper_loss(start=0) "Energy dissipated in the input and output shaft dampers";
  output Units.Energy road_loss(start=0) "Energy dissipated by rolling resistance and aero drag";
  output Units.Energy stored_energy "Kinetic, elastic and potential energy stored now";
equation
  engine.throttle = throttle;
  clutch1.tau_capacity_command = clutch1_capacity;
  clutch2.tau_capacity_command = clutch2_capacity;
  sync1.engaged = noEvent(if abs(gear_odd - 1) < 0.5 then 1 else 0);
  sync3.engaged = noEvent(if abs(gear_odd - 3) < 0.5 then 1 else 0);
  sync5.engaged = noEvent(if abs(gear_odd - 5) < 0.5 then 1 else 0);
  syncR.engaged = noEvent(if abs(gear_odd + 1) < 0.5 then 1 else 0);
  sync2.engaged = noEvent(if abs(gear_even - 2) < 0.5 then 1 else 0);
  sync4.engaged = noEvent(if abs(gear_even - 4) < 0.5 then 1 else 0);
  sync6.engaged = noEvent(if abs(gear_even - 6) < 0.5 then 1 else 0);
  vehicle.grade = grade;

  connect(engine.flange_b, inputShaft.flange_a);
  connect(inputShaft.flange_b, clutchInput.flange_a);
  connect(clutchInput.flange_b, clutch1.flange_a);
  connect(clutchInput.flange_b, clutch2.flange_a);
  connect(clutch1.flange_b, solidShaft.flange_a);
  connect(clutch2.flange_b, hollowShaft.flange_a);
  connect(solidShaft.flange_b, gear1.flange_a);
  connect(solidShaft.flange_b, gear3.flange_a);
  connect(solidShaft.flange_b, gear5.flange_a);
  connect(solidShaft.flange_b, gearR.flange_a);
  connect(hollowShaft.flange_b, gear2.flange_a);
  connect(hollowShaft.flange_b, gear4.flange_a);
  connect(hollowShaft.flange_b, gear6.flange_a);
  connect(gear1.flange_b, sync1.flange_a);
  connect(gear3.flange_b, sync3.flange_a);
  connect(gear5.flange_b, sync5.flange_a);
  connect(gearR.flange_b, syncR.flange_a);
  connect(gear2.flange_b, sync2.flange_a);
  connect(gear4.flange_b, sync4.flange_a);
  connect(gear6.flange_b, sync6.flange_a);
  connect(sync1.flange_b, finalDrive1.flange_a);
  connect(sync5.flange_b, finalDrive1.flange_a);
  connect(syncR.flange_b, finalDrive1.flange_a);
  connect(sync2.flange_b, finalDrive1.flange_a);
  connect(sync6.flange_b, finalDrive1.flange_a);
  connect(sync3.flange_b, finalDrive2.flange_a);
  connect(sync4.flange_b, finalDrive2.flange_a);
  connect(finalDrive1.flange_b, outputShaft.flange_a);
  connect(finalDrive2.flange_b, outputShaft.flange_a);
  connect(outputShaft.flange_b, halfShafts.flange_a);
  connect(halfShafts.flange_b, vehicle.flange_a);

  engine_speed = engine.w;
  engine_torque = engine.tau;
  clutch_input_speed = clutchInput.w;
  hollow_shaft_speed = hollowShaft.w;
  solid_shaft_speed = solidShaft.w;
  transfer1_speed = finalDrive1.flange_a.w;
  transfer2_speed = finalDrive2.flange_a.w;
  output_shaft_speed = outputShaft.w;
  wheel_speed = vehicle.w;
  vehicle_speed = vehicle.v;
  vehicle_acceleration = vehicle.a;
  input_shaft_torque = inputShaft.tau;
  output_shaft_torque = halfShafts.tau;
  clutch1_torque = clutch1.tau;
  clutch2_torque = clutch2.tau;
  clutch1_slip_speed = clutch1.slip_speed;
  clutch2_slip_speed = clutch2.slip_speed;
  sync_odd_slip_speed = sync1.engaged*sync1.slip_speed + sync3.engaged*sync3.slip_speed
    + sync5.engaged*sync5.slip_speed + syncR.engaged*syncR.slip_speed;
  sync_even_slip_speed = sync2.engaged*sync2.slip_speed + sync4.engaged*sync4.slip_speed
    + sync6.engaged*sync6.slip_speed;
  der(engine_work) = engine.power;
  der(clutch1_loss) = clutch1.loss_power;
  der(clutch2_loss) = clutch2.loss_power;
  der(sync_loss) = sync1.loss_power + sync3.loss_power + sync5.loss_power + syncR.loss_power
    + sync2.loss_power + sync4.loss_power + sync6.loss_power;
  der(damper_loss) = inputShaft.loss_power + halfShafts.loss_power;
  der(road_loss) = vehicle.road_loss_power;
  stored_energy = engine.kinetic_energy + clutchInput.kinetic_energy + solidShaft.kinetic_energy
    + hollowShaft.kinetic_energy + outputShaft.kinetic_energy + vehicle.kinetic_energy
    + vehicle.potential_energy + inputShaft.stored_energy + halfShafts.stored_energy
    + clutch1.stored_energy + clutch2.stored_energy + sync1.stored_energy + sync3.stored_energy
    + sync5.stored_energy + syncR.stored_energy + sync2.stored_energy + sync4.stored_energy
    + sync6.stored_energy;
end Driveline;
