# Spot-style robot model used by the simulator and the controller.
urdf: spot_arm.urdf
spheres: spot_arm_spheres.yaml
tool_link: tool                 # palm/tool point, 0.1955 m along x from arm_link_wr1
# Pinhole cameras (pixels). The hand camera matches one Spot's gripper camera (640x480, f ~ 552 px,
# ~60 deg horizontal FOV); the body cameras stand in for the front stereo pairs (rectified, wide).
cameras:
  hand:       {link: hand_optical,       width: 640, height: 480, fx: 552.0, fy: 552.0, cx: 319.5, cy: 239.5, near_m: 0.03, far_m: 5.0}
  frontleft:  {link: frontleft_optical,  width: 480, height: 360, fx: 250.0, fy: 250.0, cx: 239.5, cy: 179.5, near_m: 0.10, far_m: 5.0}
  frontright: {link: frontright_optical, width: 480, height: 360, fx: 250.0, fy: 250.0, cx: 239.5, cy: 179.5, near_m: 0.10, far_m: 5.0}
# Depth returns beyond this range are reported as 0 (no return), like a stereo camera.
depth_max_range_m: 4.0
