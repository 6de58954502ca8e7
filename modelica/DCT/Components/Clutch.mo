within DCT.Components;
model Clutch "Dry friction clutch; the torque capacity (P*C*mu of the paper) is an input"
  extends Interfaces.PartialFriction;
  input Units.Torque tau_capacity_command "Commanded torque capacity (values below zero act as zero)";
equation
  tau_capacity = noEvent(max(tau_capacity_command, 0));
end Clutch;
