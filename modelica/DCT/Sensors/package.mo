within DCT;
package Sensors "Ideal sensors"
  annotation(Documentation(info="<html><p>Ideal sensors that take no power: an absolute speed sensor and a torque sensor.</p></html>"));
end Sensors;
