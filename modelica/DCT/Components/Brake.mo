within DCT.Components;
model Brake "Friction brake: flange_a braked against flange_b (connect flange_b to a Fixed); the capacity is an input"
  extends Interfaces.PartialFriction;
  parameter Units.Torque tau_capacity_max(min=0) = 8000 "Largest capacity the brake system applies";
  input Units.Torque tau_capacity_command "Commanded brake torque capacity (values below zero act as zero)";
equation
  tau_capacity = noEvent(min(max(tau_capacity_command, 0), tau_capacity_max));
  annotation(Documentation(info="<html><p>A friction brake between flange_a (the braked shaft) and flange_b (connected to a
<code>Fixed</code>): the event-free friction of <code>Interfaces.PartialFriction</code> with the
commanded capacity, clipped to [0, tau_capacity_max]. It holds a stopped car (stiction) and slides
at the capacity while the car moves; its heat is counted in <code>loss_power</code>. The paper's
model has no brakes; the wheel brakes are added to drive any manoeuvre.</p></html>"));
end Brake;
