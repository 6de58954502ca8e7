within DCT;
package Thermal "Lumped thermal networks (after MSL Thermal.HeatTransfer) and the dual clutch's heat paths"
end Thermal;
