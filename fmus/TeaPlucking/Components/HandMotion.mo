within TeaPlucking.Components;
model HandMotion "Prescribed motion of the grasp point; reports the wrench the leaf exerts on the hand"
  input TeaPlucking.SI.Position lateral "Lateral displacement of the grasp point";
  input TeaPlucking.SI.Position vertical "Vertical displacement of the grasp point";
  input TeaPlucking.SI.Angle rotation "Rotation of the hand about X";
  TeaPlucking.SI.Force fy "Force of the leaf on the hand along Y";
  TeaPlucking.SI.Force fz "Force of the leaf on the hand along Z";
  TeaPlucking.SI.Torque mx "Moment of the leaf on the hand about X";
  TeaPlucking.Interfaces.Frame frame_b "Grasp point";
equation
  frame_b.y = lateral;
  frame_b.z = vertical;
  frame_b.phi = rotation;
  // a flow is positive into this component, so it is the leaf's action on the hand
  fy = frame_b.fy;
  fz = frame_b.fz;
  mx = frame_b.mx;
end HandMotion;
