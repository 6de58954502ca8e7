within;
package DCT "Dry dual clutch transmission driveline library (speed-based rotational connectors)"
  annotation(version="0.1.0", Documentation(info="<html><p>A library for the driveline of a dry dual clutch transmission (DCT) after Liu, Chen, Zhang and
Tian (2009), <i>A Systematic Model for Dynamics and Control of Dual Clutch Transmissions</i>, ASME J.
Mech. Des. 131(6): the engine, the two clutches on a shared input, two input shafts with their gears
and synchronizers, two transfer shafts with their final drives, the output shaft, the half shafts and
the vehicle, with the clutches' heat paths.</p>
<p>Its rotational connectors are speed-based (<code>Interfaces.Flange</code>: absolute speed and cut
torque), as the paper writes its equations in speeds; compliances carry their own twist as a state.
Friction (clutches, synchronizers, brakes) is event-free: a bristle law that is elastic while stuck
and slides at the capacity, so one integrator step never switches a regime. The model to simulate is
<code>DCT.Driveline</code>; <code>DCT.Examples</code> holds small demonstrations, and the sibling
package <code>DCTTests</code> the compiler probes.</p></html>"));
end DCT;
