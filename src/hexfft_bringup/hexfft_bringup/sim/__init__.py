"""The simulated robot: hole world, servos, rigid body, fake camera, the fake robot core and
node, and the bird's-eye calibration in the loop (pure but for the node)."""
