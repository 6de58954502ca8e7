within DCT;
package Components "Driveline components: inertias, compliances, gears, clutches, synchronizers"
  annotation(Documentation(info="<html><p>The driveline's mechanical components: rigid inertias, spring-dampers,
ideal gears, the housing, dry clutches, synchronizers and friction brakes.</p></html>"));
end Components;
