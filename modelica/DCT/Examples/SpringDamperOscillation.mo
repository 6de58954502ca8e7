within DCT.Examples;
model SpringDamperOscillation "Inertia on a spring-damper to the housing, released from a twist"
  Components.Fixed housing "Housing";
  Components.SpringDamper spring(c=2000, d=2, phi_rel(start=0.01)) "Spring-damper";
  Components.Inertia inertia(J=0.05, w(start=0)) "Oscillating inertia";
  output Units.Angle twist "Spring twist";
  output Units.AngularVelocity speed "Inertia speed";
equation
  connect(housing.flange, spring.flange_a);
  connect(spring.flange_b, inertia.flange_a);
  twist = spring.phi_rel;
  speed = inertia.w;
  annotation(Documentation(info="<html><p>An inertia on a spring-damper to the housing, released from a twist: a damped
oscillation at the natural frequency sqrt(c/J) with the damping ratio d/(2 sqrt(c J)).</p></html>"));
end SpringDamperOscillation;
