within TeaPlucking.Components;
model PetioleLargeAngle "Petiole from its base on the branch node to the grip: large-rotation co-rotational beam in bending, Kelvin-Voigt spring in tension, damage fracture at the base"
  // Geometry. A beam under a pure end moment bends into a circular arc: turned by theta at the tip, its tip sits
  // at p_arc(theta) = L*(-(1 - cos theta)/theta, sin theta/theta) from the base, in the base frame (Y lateral, Z along
  // the unbent petiole). The petiole's loads come from the tip's deviation from that arc, so that a pure moment
  // is exact at any rotation (rotation sense about X; slope sense = its negative):
  //   deflection = lateral deviation, elongation = axial deviation (base frame);
  //   tension    = axialStiffness*elongation (+ damping);
  //   shear      = EI/(L^3 P(theta))*deflection + max(tension, 0)*tipLateral/tipAxial;
  //   tip moment = EI*theta/L + L b(theta) EI/(L^3 P(theta))*deflection;
  //   base moment from the statics of the deformed petiole: tip moment + tip force x actual tip position.
  // P(theta) = S_yy EI/L^3 and b(theta) are the lateral compliance of the arc under a lateral tip force at fixed
  // tip rotation and its moment coupling, exact to first order for the inextensible arc (1/12 and 1/2 at
  // theta = 0: the clamped beam's 12EI/L^3 and 6EI/L^2):
  //   P = [theta sin^2 - 2 sin (1 - cos) + theta/2 - sin(2 theta)/4]/theta^3 - b^2,  b = [theta sin - (1 - cos)]/theta^2.
  // The quotients are evaluated as their Taylor series in theta^2 (no 0/0 at theta = 0, no event), accurate to
  // 1e-14 for |theta| <= 3.6 rad.
  // The tension acts on the line from the base to the tip, as in a taut rod (its lateral component is the
  // second shear term): a pull then adds no lever arm about the base, and a pull on a turned petiole
  // loads the fingers sideways by about tension*tan(theta/2), as the elastica does (within 8 % up to 1.5 rad;
  // beyond, the elastica leans less: 1.3 against tan(1.25) = 3.0 at 2.5 rad).
  // Approximations: the bent petiole is taken as stiff along its base axis (axialStiffness), whereas a curved
  // rod first straightens under a pull, softly, over about L - |p_arc| (2.3 mm at 1.5 rad for L = 25 mm); the
  // elastica's shift of the tip along the base axis under a lateral load is left out; the bending boundary
  // layers of a taut rod (base moment growing like sqrt(EI*tension)) are not modelled, nor the small extra bending
  // a pull gives a bent elastica (0.13 L per newton at 1.5 rad); the damper sees the rate given as
  // elongationRate (LeafOnBranch: the hand's vertical rate less the node's), not the arc's foreshortening rate,
  // so a turn along the arc at rate w meets axialDamping*L*|d(sin theta/theta)/d theta|*w of axial force; the
  // base node is taken as rigid in rotation by BranchTip, and its rotation, if any, turns the base frame.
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
  TeaPlucking.SI.Angle rotation "Rotation of the gripped end relative to the base, about X";
  TeaPlucking.SI.Position tipLateral "Lateral position of the gripped end from the base, in the base frame";
  TeaPlucking.SI.Position tipAxial "Axial position of the gripped end from the base, in the base frame";
  TeaPlucking.SI.Position arcLateral "Lateral position of the gripped end on the pure-bending arc for the current rotation";
  TeaPlucking.SI.Position arcAxial "Axial position of the gripped end on the pure-bending arc for the current rotation";
  TeaPlucking.SI.Length deflection "Lateral deviation of the gripped end from the arc (base frame)";
  TeaPlucking.SI.Length elongation "Axial deviation of the gripped end from the arc (base frame)";
  TeaPlucking.SI.TranslationalSpringConstant lateralStiffness "Lateral stiffness of the bent petiole at fixed tip rotation";
  TeaPlucking.SI.Force tension "Axial tension, positive when pulled";
  TeaPlucking.SI.Force shear "Lateral force applied at the gripped end (base frame)";
  TeaPlucking.SI.Torque tipMoment "Bending moment applied at the gripped end (slope sense: the negative of the moment about X)";
  TeaPlucking.SI.Torque baseMoment "Bending moment at the base (slope sense)";
  TeaPlucking.SI.DimensionlessRatio criterion "Fracture criterion (tension/tensileStrength)^2 + (baseMoment/bendingStrength)^2";
  TeaPlucking.SI.DimensionlessRatio damage(start=0, fixed=true) "Fracture damage at the base (breaks at 1)";
  TeaPlucking.SI.DimensionlessRatio bendingDamage(start=0, fixed=true) "Part of the damage accumulated by the bending term of the criterion";
  TeaPlucking.SI.DimensionlessRatio bendingShare(final min=0, final max=1) "Bending share of the damage, bendingDamage/damage (0 before any damage)";
protected
  parameter TeaPlucking.SI.Torque arcMomentScale = bendingStiffness/length "Moment per radian of a beam bent into an arc (EI/L)";
  parameter TeaPlucking.SI.TranslationalSpringConstant lateralScale = bendingStiffness/length^3 "Scale of the lateral stiffness (EI/L^3)";
  Real rotationSquared "rotation^2 (in rad^2), the argument of the series";
  TeaPlucking.SI.DimensionlessRatio arcLateralFactor "(1 - cos theta)/theta^2: arcLateral = -length*rotation*arcLateralFactor";
  TeaPlucking.SI.DimensionlessRatio arcAxialFactor "sin(theta)/theta: arcAxial = length*arcAxialFactor";
  TeaPlucking.SI.DimensionlessRatio lateralCompliance "P(theta): lateral compliance of the arc at fixed tip rotation, in units of L^3/EI";
  TeaPlucking.SI.DimensionlessRatio momentCoupling "b(theta): tip moment per lateral tip force at fixed tip rotation, in units of L";
  TeaPlucking.SI.Position relativeY "Global lateral offset of the gripped end from the base";
  TeaPlucking.SI.Position relativeZ "Global vertical offset of the gripped end from the base (length included)";
equation
  assert(length > 0, "Petiole: length must be > 0");
  assert(tensileStrength > 0, "Petiole: tensileStrength must be > 0");
  assert(bendingStrength > 0, "Petiole: bendingStrength must be > 0");
  assert(bendingStiffness > 0, "Petiole: bendingStiffness must be > 0");
  rotation = frame_b.phi - frame_a.phi;
  rotationSquared = rotation^2;
  arcLateralFactor =
    0.5 + rotationSquared*(-0.041666666666666664 + rotationSquared*(0.001388888888888889 +
    rotationSquared*(-2.48015873015873e-05 + rotationSquared*(2.755731922398589e-07 +
    rotationSquared*(-2.08767569878681e-09 + rotationSquared*(1.1470745597729725e-11 +
    rotationSquared*(-4.779477332387385e-14 + rotationSquared*(1.5619206968586225e-16 +
    rotationSquared*(-4.110317623312165e-19 + rotationSquared*(8.896791392450574e-22 +
    rotationSquared*(-1.6117375710961184e-24 + rotationSquared*(2.4795962632247976e-27 +
    rotationSquared*(-3.279889237069838e-30)))))))))))));
  arcAxialFactor =
    1.0 + rotationSquared*(-0.16666666666666666 + rotationSquared*(0.008333333333333333 +
    rotationSquared*(-0.0001984126984126984 + rotationSquared*(2.7557319223985893e-06 +
    rotationSquared*(-2.505210838544172e-08 + rotationSquared*(1.6059043836821613e-10 +
    rotationSquared*(-7.647163731819816e-13 + rotationSquared*(2.8114572543455206e-15 +
    rotationSquared*(-8.22063524662433e-18 + rotationSquared*(1.9572941063391263e-20 +
    rotationSquared*(-3.868170170630684e-23 + rotationSquared*(6.446950284384474e-26 +
    rotationSquared*(-9.183689863795546e-29)))))))))))));
  lateralCompliance =
    0.08333333333333333 + rotationSquared*(-0.025 + rotationSquared*(0.003224206349206349 +
    rotationSquared*(-0.00021219135802469136 + rotationSquared*(8.555295013628347e-06 +
    rotationSquared*(-2.3494381133270021e-07 + rotationSquared*(4.698512986376743e-09 +
    rotationSquared*(-7.165373673666806e-11 + rotationSquared*(8.6199690449996e-13 +
    rotationSquared*(-8.396067517375506e-15 + rotationSquared*(6.760117663746248e-17 +
    rotationSquared*(-4.576079480692606e-19 + rotationSquared*(2.6413156955067805e-21 +
    rotationSquared*(-1.3155978534862209e-23 + rotationSquared*(5.712893902202735e-26 +
    rotationSquared*(-2.1821596262872455e-28 + rotationSquared*(7.3893236020668935e-31 +
    rotationSquared*(-2.233614886814336e-33 + rotationSquared*(6.06411281487262e-36 +
    rotationSquared*(-1.4868775775267032e-38 + rotationSquared*(3.3089519918250686e-41 +
    rotationSquared*(-6.71381563558698e-44 + rotationSquared*(1.2470782166743747e-46 +
    rotationSquared*(-2.128593616587057e-49)))))))))))))))))))))));
  momentCoupling =
    0.5 + rotationSquared*(-0.125 + rotationSquared*(0.006944444444444444 +
    rotationSquared*(-0.00017361111111111112 + rotationSquared*(2.48015873015873e-06 +
    rotationSquared*(-2.296443268665491e-08 + rotationSquared*(1.4911969277048643e-10 +
    rotationSquared*(-7.169215998581078e-13 + rotationSquared*(2.6552651846596585e-15 +
    rotationSquared*(-7.809603484293113e-18 + rotationSquared*(1.8683261924146203e-20 +
    rotationSquared*(-3.706996413521072e-23 + rotationSquared*(6.198990658061994e-26 +
    rotationSquared*(-8.855700940088562e-29)))))))))))));
  arcLateral = -length*rotation*arcLateralFactor;
  arcAxial = length*arcAxialFactor;
  relativeY = frame_b.y - frame_a.y;
  relativeZ = length + frame_b.z - frame_a.z;
  tipLateral = cos(frame_a.phi)*relativeY + sin(frame_a.phi)*relativeZ;
  tipAxial = cos(frame_a.phi)*relativeZ - sin(frame_a.phi)*relativeY;
  deflection = tipLateral - arcLateral;
  elongation = tipAxial - arcAxial;
  lateralStiffness = lateralScale/lateralCompliance;
  tension = engagement*(axialStiffness*elongation + axialDamping*elongationRate);
  // the tension on the line through the base (the floor on tipAxial only matters near theta = pi, or once the hand
  // pushes the tip down to the base)
  shear = engagement*lateralStiffness*deflection + max(tension, 0)*tipLateral/max(tipAxial, 0.05*length);
  tipMoment = -engagement*(arcMomentScale*rotation + length*momentCoupling*lateralStiffness*deflection);
  // statics of the deformed petiole: tip moment plus the tip force's moment about the base
  baseMoment = tipMoment + tipAxial*shear - tipLateral*tension;
  frame_b.fy = cos(frame_a.phi)*shear - sin(frame_a.phi)*tension;
  frame_b.fz = sin(frame_a.phi)*shear + cos(frame_a.phi)*tension;
  frame_b.mx = -tipMoment;
  frame_a.fy = -frame_b.fy;
  frame_a.fz = -frame_b.fz;
  frame_a.mx = baseMoment;
  // compression does not break the petiole; tension and bending interact elliptically
  criterion = (max(tension, 0)/tensileStrength)^2 + (baseMoment/bendingStrength)^2;
  der(damage) = if criterion > 1 then (criterion - 1)/fractureTime else 0;
  // the bending term's part of the damage rate: a break by bending (Oritsumi) ends near 1, by tension (Kakitsumi) near 0
  der(bendingDamage) = if criterion > 1 then (criterion - 1)/fractureTime*(baseMoment/bendingStrength)^2/criterion else 0;
  // the floor guards the division before any damage (bendingDamage <= damage keeps the share within [0, 1])
  bendingShare = bendingDamage/max(damage, 1e-12);
end PetioleLargeAngle;
