within;
package DCT "Dry dual clutch transmission driveline library (speed-based rotational connectors)"
  annotation(version="0.1.0");
end DCT;
