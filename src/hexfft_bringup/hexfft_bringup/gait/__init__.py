"""The gait brain: the gait manager (photograph, estimate, plan, walk, stop safely), its node,
and footfall planning against a twin of the CPG controller (pure but for the node)."""
