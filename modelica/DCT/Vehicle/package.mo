within DCT;
package Vehicle "Vehicle body and road load"
end Vehicle;
