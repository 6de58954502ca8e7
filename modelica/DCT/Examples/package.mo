within DCT;
package Examples "Demonstrations of the components: clutch lock-up and heating, coast-down, gear kinematics, oscillation"
  annotation(Documentation(info="<html><p>Small demonstrations of the library's components, each checked against its
analytic solution by the tests: two inertias joined by a clutch that slips and locks, a clutch
heating its thermal network, a vehicle coasting down, torque through an ideal gear, an inertia
oscillating on a spring-damper. The compiler probes are in the package <code>DCTTests</code>.</p></html>"));
end Examples;
