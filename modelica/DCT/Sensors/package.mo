within DCT;
package Sensors "Ideal sensors"
end Sensors;
