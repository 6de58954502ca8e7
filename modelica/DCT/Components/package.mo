within DCT;
package Components "Driveline components: inertias, compliances, gears, clutches, synchronizers"
end Components;
