within DCT.Components;
model Brake "Friction brake: flange_a braked against flange_b (connect flange_b to a Fixed); the capacity is an input"
  extends Interfaces.PartialFriction;
  parameter Units.Torque tau_capacity_max(min=0) = 8000 "Largest capacity the brake system applies";
  input Units.Torque tau_capacity_command "Commanded brake torque capacity (values below zero act as zero)";
equation
  tau_capacity = noEvent(min(max(tau_capacity_command, 0), tau_capacity_max));
end Brake;
