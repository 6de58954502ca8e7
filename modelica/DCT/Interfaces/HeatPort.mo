within DCT.Interfaces;
connector HeatPort "Thermal port: temperature and heat flow rate into the component"
  Units.Temperature T "Port temperature";
  flow Units.HeatFlowRate Q_flow "Heat flow rate into the component at this port";
  annotation(Documentation(info="<html><p>Thermal connector: the port temperature <code>T</code> and the heat flow rate
<code>Q_flow</code> into the component (a flow), as the MSL's
<code>Modelica.Thermal.HeatTransfer.Interfaces.HeatPort</code>.</p></html>"));
end HeatPort;
