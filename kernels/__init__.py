"""Taichi kernels of the fused step: one pipeline stage per module.

fields       allocation of Model / State / Scratch / IO fields (env axis first, layout switch)
spatial      spatial-vector algebra, rotations, the pairwise sum tree, the 6x6 solve
rng          counter-based hash RNG keyed by (env seed, step, channel)
kinematics   forward pass: body poses, joint motion subspaces, velocities, spatial inertias
forces       gravity, elastic ground with friction, ropes -> bias wrenches
actuators    motor targets and the implicit joint-space torques (servos, springs, limits)
aba          Featherstone's articulated-body algorithm (backward pass, root, forward pass)
integrate    semi-implicit Euler with exact quaternion re-normalisation
sensors      sensor channels and sensor noise
controllers  the controller hook and the simple controllers of the engine
step         the fused kernel that advances all envs by many control steps
"""
