within DCT;
package Examples "Small test models compiled by the same pipeline as the Driveline"
end Examples;
