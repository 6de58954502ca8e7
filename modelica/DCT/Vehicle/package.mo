within DCT;
package Vehicle "Vehicle body and road load"
  annotation(Documentation(info="<html><p>The vehicle body and its road load on the wheel axis.</p></html>"));
end Vehicle;
