within TeaPlucking;
package Interfaces "Connectors"
end Interfaces;
