within DCT;
package Interfaces "Connectors and partial base classes"
end Interfaces;
