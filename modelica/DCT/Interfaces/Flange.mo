within DCT.Interfaces;
connector Flange "Speed-based rotational flange: absolute speed and cut torque"
  Units.AngularVelocity w "Absolute angular velocity of the flange";
  flow Units.Torque tau "Cut torque acting on the component at this flange";
  annotation(Documentation(info="<html><p>Rotational connector in speed form: the absolute angular velocity <code>w</code> and the
cut torque <code>tau</code> (a flow: the torques at a connection sum to zero). Positive torque acts on
the component in the direction of positive speed. The paper's Eqs. (1)-(34) are written in speeds,
so no component needs an absolute angle.</p></html>"));
end Flange;
