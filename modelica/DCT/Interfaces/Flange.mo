within DCT.Interfaces;
connector Flange "Speed-based rotational flange: absolute speed and cut torque"
  Units.AngularVelocity w "Absolute angular velocity of the flange";
  flow Units.Torque tau "Cut torque acting on the component at this flange";
end Flange;
