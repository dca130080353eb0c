within TeaPlucking;
model LeafOnBranchLargeAngle "LeafOnBranch with the large-rotation petiole (PetioleLargeAngle): rotations up to 3 rad"
  // ---- leaf and branch properties (each trial sets its own) ----
  // The upper bounds on stiffness and damping and the lower ones on mass and slip viscosity keep every mode
  // within the stability region of the FMU's 0.5 ms Runge-Kutta step (omega h < 2.8); see the build.
  parameter TeaPlucking.SI.TranslationalSpringConstant branchStiffness(final min=1e-3, final max=5000) = 300 "Branch stiffness k at the node: vertical force per unit of lift (tens to about a thousand N/m)";
  parameter TeaPlucking.SI.TranslationalSpringConstant branchLateralStiffness(final min=1e-3, final max=5000) = 300 "Lateral stiffness of the branch at the node";
  parameter TeaPlucking.SI.Mass branchMass(final min=0.01, final max=1) = 0.03 "Effective moving mass of the branch tip";
  parameter TeaPlucking.SI.TranslationalDampingConstant branchDamping(final min=0) = 1 "Damping of the branch node";
  parameter TeaPlucking.SI.Length petioleLength(final min=1e-3) = 0.025 "Free length from the petiole base to the grip point";
  parameter TeaPlucking.SI.TranslationalSpringConstant petioleAxialStiffness(final min=1, final max=5e4) = 3e4 "Axial stiffness of petiole and leaf base";
  parameter TeaPlucking.SI.TranslationalDampingConstant petioleAxialDamping(final min=0, final max=50) = 20 "Axial material damping of the petiole";
  parameter TeaPlucking.SI.BendingStiffness petioleBendingStiffness(final min=1e-9) = 2.5e-5 "Bending stiffness EI of the petiole";
  parameter TeaPlucking.SI.Force petioleTensileStrength(final min=1e-3) = 6 "Pull that breaks the petiole without bending";
  parameter TeaPlucking.SI.Torque petioleBendingStrength(final min=1e-6) = 2.0e-3 "Base moment that breaks the petiole without pull";
  parameter TeaPlucking.SI.Time petioleFractureTime(final min=1e-3) = 0.3 "Time constant of petiole damage growth";
  parameter TeaPlucking.SI.Force gripNormalForce(final min=0) = 10 "Total pinch force of the fingers on the leaf";
  parameter TeaPlucking.SI.DimensionlessRatio gripFriction(final min=0) = 0.5 "Friction coefficient between finger pads and leaf";
  parameter TeaPlucking.SI.TranslationalDampingConstant gripSlipViscosity(final min=10, final max=1000) = 10 "Extra force per slip speed beyond static friction";
  parameter TeaPlucking.SI.Length gripLength(final min=1e-4) = 0.012 "Length of leaf held between the fingers";
  parameter TeaPlucking.SI.Force bladeTearStrength(final min=1e-3) = 0.12 "Lateral load the blade carries at the fingers without tearing";
  parameter TeaPlucking.SI.Time bladeTearTime(final min=1e-3) = 0.15 "Time constant of tear damage growth";
  parameter TeaPlucking.SI.Energy bladeTearEnergy(final min=1e-6) = 0.1 "Frictional work under load that tears the blade";
  // ---- the hand's motion, from the grasp pose ----
  input TeaPlucking.SI.Position y(start=0) "Lateral displacement of the grasp point from the grasp pose";
  input TeaPlucking.SI.Position z(start=0) "Vertical displacement of the grasp point from the grasp pose";
  input TeaPlucking.SI.Angle thetaX(start=0) "Rotation of the hand about X from the grasp pose";
  input TeaPlucking.SI.Velocity dz(start=0) "Vertical velocity of the grasp point (time derivative of z)";
  // ---- what the robot feels and what happens to the leaf ----
  output TeaPlucking.SI.Force Fy "Reaction force of the leaf on the hand along Y";
  output TeaPlucking.SI.Force Fz "Reaction force of the leaf on the hand along Z";
  output TeaPlucking.SI.Torque Mx "Reaction moment of the leaf on the hand about X";
  output TeaPlucking.SI.Force petioleTension "Axial tension in the petiole";
  output TeaPlucking.SI.Torque petioleBaseMoment "Bending moment at the petiole base";
  output TeaPlucking.SI.DimensionlessRatio fractureCriterion "Petiole fracture criterion (damage grows above 1)";
  output TeaPlucking.SI.DimensionlessRatio petioleDamage "Petiole fracture damage (breaks at 1)";
  output TeaPlucking.SI.DimensionlessRatio fractureBendingShare(final min=0, final max=1) "Share of the petiole damage due to bending: near 1 for a break by bending (Oritsumi), near 0 by tension (Kakitsumi); 0 before any damage";
  output Boolean detached "The petiole has broken: the leaf is off the branch";
  output TeaPlucking.SI.Position slip "Distance the leaf has slid through the fingers";
  output Boolean pulledOut "The leaf has slid out of the fingers";
  output TeaPlucking.SI.Force gripLateralForce "Lateral load on the blade at the fingers";
  output TeaPlucking.SI.DimensionlessRatio tearDamage "Tear damage of the blade at the fingers (tears at 1)";
  output Boolean torn "The blade has torn at the fingers: only part of the leaf is picked";
  output TeaPlucking.SI.Position branchLift "Vertical displacement of the branch node";
  TeaPlucking.Components.HandMotion hand(lateral=y, vertical=z, rotation=thetaX) "The robot's grasp point";
  TeaPlucking.Components.Grip grip(normalForce=gripNormalForce, frictionCoefficient=gripFriction, slipViscosity=gripSlipViscosity, heldLength=gripLength, tearStrength=bladeTearStrength, tearTime=bladeTearTime, tearEnergy=bladeTearEnergy) "The fingers on the leaf";
  TeaPlucking.Components.PetioleLargeAngle petiole(length=petioleLength, axialStiffness=petioleAxialStiffness, axialDamping=petioleAxialDamping, bendingStiffness=petioleBendingStiffness, tensileStrength=petioleTensileStrength, bendingStrength=petioleBendingStrength, fractureTime=petioleFractureTime) "The petiole";
  TeaPlucking.Components.BranchTip branch(stiffness=branchStiffness, lateralStiffness=branchLateralStiffness, mass=branchMass, damping=branchDamping) "The branch node";
  TeaPlucking.SI.DimensionlessRatio engagement "1 while the leaf links hand and branch, 0 once detached, torn or pulled out";
equation
  connect(hand.frame_b, grip.frame_a);
  connect(grip.frame_b, petiole.frame_b);
  connect(petiole.frame_a, branch.frame_a);
  // every way off ends the load path, so the first of the three decides the outcome
  engagement = if petiole.damage < 1 and grip.tearDamage < 1 and grip.slip < gripLength then 1 else 0;
  petiole.engagement = engagement;
  // the damper sees the hand's approach to the node; leaving out the slip rate keeps the equations free of an
  // algebraic loop (slip depends on the load, which would depend on the slip rate) and, while the leaf slips,
  // adds petioleAxialDamping to the grip's slip resistance
  petiole.elongationRate = dz - branch.vz;
  Fy = hand.fy;
  Fz = hand.fz;
  Mx = hand.mx;
  petioleTension = petiole.tension;
  petioleBaseMoment = petiole.baseMoment;
  fractureCriterion = petiole.criterion;
  petioleDamage = petiole.damage;
  fractureBendingShare = petiole.bendingShare;
  detached = petiole.damage >= 1;
  slip = grip.slip;
  pulledOut = grip.slip >= gripLength;
  gripLateralForce = grip.frame_a.fy;
  tearDamage = grip.tearDamage;
  torn = grip.tearDamage >= 1;
  branchLift = branch.z;
end LeafOnBranchLargeAngle;
