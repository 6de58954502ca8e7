within DCT.Components;
model Fixed "Flange fixed to the housing (zero speed)"
  Interfaces.Flange flange "Fixed flange";
equation
  flange.w = 0;
  annotation(Documentation(info="<html><p>A flange fixed to the housing: its speed is zero, whatever torque it takes.</p></html>"));
end Fixed;
