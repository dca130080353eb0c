within ;
package TeaPlucking "A tea leaf gripped by a robot hand on a compliant branch: the plant of the tea_cosim study"
  annotation(Documentation(info="<html>
<p>The leaf is held by the fingers near its petiole. The hand's motion (lateral y, vertical z, rotation
thetaX about X, all from the grasp pose) is passed through a friction grip into the petiole, modelled as
a short beam in bending plus a spring in tension, whose base sits on a branch node that moves on the
branch's own compliance. Three damage states decide every outcome: the petiole breaks (success), the blade
tears at the fingers (partial success) or the leaf slides out of the fingers (failure).</p>
<p>All displacements are measured from the static equilibrium at the grasp, so gravity does not appear.
Numbers are plausible magnitudes, not measurements: see each parameter's description.</p>
</html>"));
end TeaPlucking;
