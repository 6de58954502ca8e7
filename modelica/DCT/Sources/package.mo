within DCT;
package Sources "Torque sources: engine, external torque"
  annotation(Documentation(info="<html><p>Torque sources: the engine and an external torque.</p></html>"));
end Sources;
