within DCTTests;
model InertiaChain "Chain of n equal inertias and springs fixed to the housing at one end, built with arrays"
  constant Integer n = 4 "Number of inertias";
  parameter DCT.Units.Inertia J(min=1e-9) = 0.01 "Inertia of each element";
  parameter DCT.Units.RotationalSpringConstant c(min=0) = 1000 "Stiffness of each spring";
  DCT.Components.Fixed housing "Housing";
  DCT.Components.SpringDamper spring[n](each c=c, each d=0) "Springs: spring[1] to the housing, spring[i] between inertia i-1 and i";
  DCT.Components.Inertia inertia[n](each J=J) "Inertias";
  output DCT.Units.AngularVelocity speed[n] "Speed of each inertia";
  output DCT.Units.Angle twist[n] "Twist of each spring";
equation
  connect(housing.flange, spring[1].flange_a);
  for i in 1:n loop
    connect(spring[i].flange_b, inertia[i].flange_a);
    speed[i] = inertia[i].w;
    twist[i] = spring[i].phi_rel;
  end for;
  for i in 1:n - 1 loop
    connect(inertia[i].flange_b, spring[i + 1].flange_a);
  end for;
  annotation(Documentation(info="<html><p>A chain of n equal inertias and springs fixed to the housing at one end, built with component arrays and connections in for loops: its eigenfrequencies are those of the discrete chain, 2 sqrt(c/J) sin((2k - 1) pi / (2 (2n + 1))).</p></html>"));
end InertiaChain;
