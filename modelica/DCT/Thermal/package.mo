within DCT;
package Thermal "Lumped thermal networks (after MSL Thermal.HeatTransfer) and the dual clutch's heat paths"
  annotation(Documentation(info="<html><p>Lumped thermal networks after the Modelica Standard Library's
<code>Thermal.HeatTransfer</code> (heat capacitors, conductors, convection, a fixed temperature), and
the heat paths of a dry dual clutch built from them.</p></html>"));
end Thermal;
