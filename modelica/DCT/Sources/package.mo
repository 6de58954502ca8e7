within DCT;
package Sources "Torque sources: engine, external torque"
end Sources;
