within DCT.Interfaces;
connector HeatPort "Thermal port: temperature and heat flow rate into the component"
  Units.Temperature T "Port temperature";
  flow Units.HeatFlowRate Q_flow "Heat flow rate into the component at this port";
end HeatPort;
