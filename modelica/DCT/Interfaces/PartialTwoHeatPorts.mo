within DCT.Interfaces;
partial model PartialTwoHeatPorts "Thermal element between two heat ports, carrying the heat flow from port_a to port_b"
  HeatPort port_a "Heat port a";
  HeatPort port_b "Heat port b";
  Units.HeatFlowRate Q_flow "Heat flow rate from port_a to port_b";
  Real dT(unit="K") "Temperature difference port_a.T - port_b.T";
equation
  dT = port_a.T - port_b.T;
  port_a.Q_flow = Q_flow;
  port_b.Q_flow = -Q_flow;
  annotation(Documentation(info="<html><p>A thermal element between two heat ports carrying the heat flow
<code>Q_flow</code> from port_a to port_b, driven by the temperature difference <code>dT</code>; the
extending class gives the law (conduction, convection).</p></html>"));
end PartialTwoHeatPorts;
