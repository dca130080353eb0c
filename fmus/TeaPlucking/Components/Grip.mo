within TeaPlucking.Components;
model Grip "Fingers pinching the leaf: rigid across, Coulomb-limited along the leaf with viscous slip, and blade tear"
  parameter TeaPlucking.SI.Force normalForce(final min=0) = 10 "Total pinch force of the fingertips on the leaf (assumption: a few newtons for a 3-finger hand)";
  parameter TeaPlucking.SI.DimensionlessRatio frictionCoefficient(final min=0) = 0.5 "Friction coefficient between finger pads and the leaf (assumption: rubber on a waxy leaf)";
  parameter TeaPlucking.SI.TranslationalDampingConstant slipViscosity(final min=10, final max=1000) = 10 "Extra force per slip speed once static friction is exceeded (assumption; regularises stick-slip)";
  parameter TeaPlucking.SI.Length heldLength(final min=1e-4) = 0.012 "Length of leaf held between the fingers; slipping farther pulls it out";
  parameter TeaPlucking.SI.Force tearStrength(final min=1e-3) = 0.12 "Lateral load the blade carries at the fingers without tearing (assumption: below 2*bendingStrength/length, so that a sideways pull tears the blade before it breaks the petiole)";
  parameter TeaPlucking.SI.Time tearTime(final min=1e-3) = 0.15 "Time constant of tear damage growth under lateral overload";
  parameter TeaPlucking.SI.Energy tearEnergy(final min=1e-6) = 0.1 "Frictional work under load that tears the blade by itself (assumption)";
  TeaPlucking.Interfaces.Frame frame_a "Hand side";
  TeaPlucking.Interfaces.Frame frame_b "Leaf side";
  TeaPlucking.SI.Position slip(start=0, fixed=true) "Distance the leaf has slid out through the fingers";
  TeaPlucking.SI.Velocity slipRate "Rate of slip";
  TeaPlucking.SI.DimensionlessRatio tearDamage(start=0, fixed=true) "Tear damage of the blade at the fingers (tears at 1)";
  TeaPlucking.SI.Force frictionLimit "Largest load the grip holds without slipping";
  TeaPlucking.SI.Force load "Resultant in-plane load carried by the grip";
  TeaPlucking.SI.DimensionlessRatio tearCriterion "Lateral load over tear strength";
equation
  assert(normalForce > 0, "Grip: normalForce must be > 0");
  assert(frictionCoefficient > 0, "Grip: frictionCoefficient must be > 0");
  assert(heldLength > 0, "Grip: heldLength must be > 0");
  frame_b.y = frame_a.y;
  frame_b.phi = frame_a.phi;
  frame_b.z = frame_a.z - slip;
  frame_a.fy + frame_b.fy = 0;
  frame_a.fz + frame_b.fz = 0;
  frame_a.mx + frame_b.mx = 0;
  frictionLimit = frictionCoefficient*normalForce;
  load = sqrt(frame_a.fy^2 + frame_a.fz^2);
  // friction cone on the resultant; only the axial component slides (lateral load tears instead)
  slipRate = if load > frictionLimit then (load - frictionLimit)/slipViscosity*frame_a.fz/load else 0;
  der(slip) = slipRate;
  tearCriterion = abs(frame_a.fy)/tearStrength;
  der(tearDamage) = (if tearCriterion > 1 then (tearCriterion - 1)/tearTime else 0) + abs(slipRate)*load/tearEnergy;
end Grip;
