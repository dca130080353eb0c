within TeaPlucking.Components;
model BranchTip "The branch node carrying the petiole: a point mass on the branch's vertical and lateral springs"
  parameter TeaPlucking.SI.TranslationalSpringConstant stiffness(final min=1e-3, final max=5000) = 300 "Vertical stiffness k of the branch at the node: force per unit of lift";
  parameter TeaPlucking.SI.TranslationalSpringConstant lateralStiffness(final min=1e-3, final max=5000) = 300 "Lateral stiffness of the branch at the node";
  parameter TeaPlucking.SI.Mass mass(final min=0.01, final max=1) = 0.03 "Effective moving mass of the branch tip (assumption)";
  parameter TeaPlucking.SI.TranslationalDampingConstant damping(final min=0) = 1 "Damping of the branch against the air and the bush";
  TeaPlucking.Interfaces.Frame frame_a "Node, where the petiole base sits";
  TeaPlucking.SI.Position y(start=0, fixed=true) "Lateral displacement of the node";
  TeaPlucking.SI.Position z(start=0, fixed=true) "Vertical displacement of the node";
  TeaPlucking.SI.Velocity vy(start=0, fixed=true) "Lateral velocity of the node";
  TeaPlucking.SI.Velocity vz(start=0, fixed=true) "Vertical velocity of the node";
equation
  assert(stiffness > 0, "BranchTip: stiffness must be > 0");
  frame_a.y = y;
  frame_a.z = z;
  // the branch is taken as torsionally rigid: the base moment goes into it without turning the node
  frame_a.phi = 0;
  der(y) = vy;
  der(z) = vz;
  mass*der(vy) = frame_a.fy - lateralStiffness*y - damping*vy;
  mass*der(vz) = frame_a.fz - stiffness*z - damping*vz;
end BranchTip;
