within TeaPlucking.Components;
model Petiole "Petiole from its base on the branch node to the grip: Euler-Bernoulli beam in bending, Kelvin-Voigt spring in tension, damage fracture at the base"
  parameter TeaPlucking.SI.Length length(final min=1e-3) = 0.025 "Free length from the petiole base to the grip point";
  parameter TeaPlucking.SI.TranslationalSpringConstant axialStiffness(final min=1, final max=5e4) = 3e4 "Axial stiffness of petiole and leaf base (assumption: far stiffer than the branch)";
  parameter TeaPlucking.SI.TranslationalDampingConstant axialDamping(final min=0, final max=50) = 20 "Axial material damping (damps the node's fast mode)";
  parameter TeaPlucking.SI.BendingStiffness bendingStiffness(final min=1e-9) = 2.5e-5 "Bending stiffness EI (E about 0.1 GPa, diameter about 1.5 mm)";
  parameter TeaPlucking.SI.Force tensileStrength(final min=1e-3) = 6 "Pull that breaks the petiole without bending (a few newtons)";
  parameter TeaPlucking.SI.Torque bendingStrength(final min=1e-6) = 2.0e-3 "Base moment that breaks the petiole without pull";
  parameter TeaPlucking.SI.Time fractureTime(final min=1e-3) = 0.3 "Time constant of damage growth while the criterion exceeds 1";
  input TeaPlucking.SI.DimensionlessRatio engagement "1 while the leaf links hand and branch, 0 once it is off";
  input TeaPlucking.SI.Velocity elongationRate "Rate of axial elongation (for the damping)";
  TeaPlucking.Interfaces.Frame frame_a "Base, on the branch node";
  TeaPlucking.Interfaces.Frame frame_b "Gripped end";
  TeaPlucking.SI.Length deflection "Lateral deflection of the gripped end relative to the base";
  TeaPlucking.SI.Angle slope "Slope of the gripped end (dy/dz, the negative of the rotation about X)";
  TeaPlucking.SI.Length elongation "Axial elongation";
  TeaPlucking.SI.Force tension "Axial tension, positive when pulled";
  TeaPlucking.SI.Force shear "Lateral force applied at the gripped end";
  TeaPlucking.SI.Torque tipMoment "Bending moment applied at the gripped end (slope sense)";
  TeaPlucking.SI.Torque baseMoment "Bending moment at the base (slope sense)";
  TeaPlucking.SI.DimensionlessRatio criterion "Fracture criterion (tension/tensileStrength)^2 + (baseMoment/bendingStrength)^2";
  TeaPlucking.SI.DimensionlessRatio damage(start=0, fixed=true) "Fracture damage at the base (breaks at 1)";
  TeaPlucking.SI.DimensionlessRatio bendingDamage(start=0, fixed=true) "Part of the damage accumulated by the bending term of the criterion";
  TeaPlucking.SI.DimensionlessRatio bendingShare(final min=0, final max=1) "Bending share of the damage, bendingDamage/damage (0 before any damage)";
protected
  parameter Real kShear(unit="N/m") = 12*bendingStiffness/length^3 "Lateral stiffness of the clamped beam";
  parameter Real kCouple(unit="N") = 6*bendingStiffness/length^2 "Coupling of deflection and slope";
  parameter Real kRot(unit="N.m") = 4*bendingStiffness/length "Rotational stiffness of the clamped beam";
equation
  assert(tensileStrength > 0, "Petiole: tensileStrength must be > 0");
  assert(bendingStrength > 0, "Petiole: bendingStrength must be > 0");
  assert(bendingStiffness > 0, "Petiole: bendingStiffness must be > 0");
  deflection = frame_b.y - frame_a.y;
  slope = -(frame_b.phi - frame_a.phi);
  elongation = frame_b.z - frame_a.z;
  tension = engagement*(axialStiffness*elongation + axialDamping*elongationRate);
  // stiffness matrix of a beam clamped at the base, loaded at the tip
  shear = engagement*(kShear*deflection - kCouple*slope);
  tipMoment = engagement*(kRot*slope - kCouple*deflection);
  baseMoment = tipMoment + shear*length;
  frame_b.fy = shear;
  frame_b.fz = tension;
  frame_b.mx = -tipMoment;
  frame_a.fy = -shear;
  frame_a.fz = -tension;
  frame_a.mx = baseMoment;
  // compression does not break the petiole; tension and bending interact elliptically
  criterion = (max(tension, 0)/tensileStrength)^2 + (baseMoment/bendingStrength)^2;
  der(damage) = if criterion > 1 then (criterion - 1)/fractureTime else 0;
  // the bending term's part of the damage rate: a break by bending (Oritsumi) ends near 1, by tension (Kakitsumi) near 0
  der(bendingDamage) = if criterion > 1 then (criterion - 1)/fractureTime*(baseMoment/bendingStrength)^2/criterion else 0;
  // the floor guards the division before any damage (bendingDamage <= damage keeps the share within [0, 1])
  bendingShare = bendingDamage/max(damage, 1e-12);
end Petiole;
