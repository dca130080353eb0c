within TeaPlucking.Interfaces;
connector Frame "Planar frame in the Y-Z plane: position and rotation about X, paired with the cut force and moment"
  TeaPlucking.SI.Position y "Lateral displacement from the rest configuration";
  TeaPlucking.SI.Position z "Vertical displacement from the rest configuration";
  TeaPlucking.SI.Angle phi "Rotation about the X axis from the rest configuration";
  flow TeaPlucking.SI.Force fy "Cut force along Y, positive into the component";
  flow TeaPlucking.SI.Force fz "Cut force along Z, positive into the component";
  flow TeaPlucking.SI.Torque mx "Cut moment about X, positive into the component";
end Frame;
