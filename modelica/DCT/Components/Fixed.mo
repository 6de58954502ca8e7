within DCT.Components;
model Fixed "Flange fixed to the housing (zero speed)"
  Interfaces.Flange flange "Fixed flange";
equation
  flange.w = 0;
end Fixed;
