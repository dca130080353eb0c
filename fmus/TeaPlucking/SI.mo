within TeaPlucking;
package SI "The few SI types the package uses (Modelica.Units.SI is not available to the build)"
  type Length = Real(final quantity="Length", final unit="m");
  type Position = Real(final quantity="Length", final unit="m");
  type Velocity = Real(final quantity="Velocity", final unit="m/s");
  type Angle = Real(final quantity="Angle", final unit="rad");
  type Force = Real(final quantity="Force", final unit="N");
  type Torque = Real(final quantity="Torque", final unit="N.m");
  type Mass = Real(final quantity="Mass", final unit="kg", min=0);
  type Time = Real(final quantity="Time", final unit="s");
  type Energy = Real(final quantity="Energy", final unit="J");
  type TranslationalSpringConstant = Real(final quantity="TranslationalSpringConstant", final unit="N/m");
  type TranslationalDampingConstant = Real(final quantity="TranslationalDampingConstant", final unit="N.s/m");
  type BendingStiffness = Real(final quantity="BendingStiffness", final unit="N.m2");
  type DimensionlessRatio = Real(final quantity="DimensionlessRatio", final unit="1");
end SI;
