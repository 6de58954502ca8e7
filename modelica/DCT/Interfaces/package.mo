within DCT;
package Interfaces "Connectors and partial base classes"
  annotation(Documentation(info="<html><p>The connectors and partial base classes the components extend: the speed-based
rotational flange, the thermal heat port, a component between two flanges, a compliance that
carries its own twist, event-free friction between two flanges and a thermal element between two
ports.</p></html>"));
end Interfaces;
