# Joint map of a ros2_control hexapod for joint_relay_node (robot_file parameter); format in
# hexfft_bringup.controller_map and docs/recording.md. Copy and edit it for your robot's URDF.
#
# Each entry is one joint of the controller, in the controller's `joints` order:
#   name        the URDF / ros2_control joint name
#   follows     the hexfft joint it takes its angle from (lf, rf, lm, rm, lr, rr x coxa, femur,
#               tibia; default: name)
#   sign        +1 or -1 (default +1): -1 where the URDF joint axis points the other way
#   offset_rad  the URDF zero minus the hexfft zero, rad (default 0)
# hexfft's zero and directions (docs/architecture.md): coxa 0 = leg radially out, + = CCW seen
# from above; femur 0 = horizontal, + = knee up; tibia 0 = in line with the femur, + = bent down.
#
# This example: legs numbered 1..6 clockwise from the right front, coxa axes +z (same direction
# as hexfft), femur and tibia axes along each leg's tangent pointing CCW round the body, so a
# positive URDF femur angle lowers the knee (sign -1) and a positive tibia angle lifts the foot
# (sign -1); the URDF tibia zero is bent 90 degrees down from the femur, so its angle is
# pi/2 - hexfft's (sign -1, offset +pi/2). CHECK every sign and offset on your robot, one joint at a time, before walking.
robot: generic_ros2_control_hexapod
joints:
  - {name: leg1_coxa_joint, follows: rf_coxa}
  - {name: leg1_femur_joint, follows: rf_femur, sign: -1}
  - {name: leg1_tibia_joint, follows: rf_tibia, sign: -1, offset_rad: 1.5707963}
  - {name: leg2_coxa_joint, follows: rm_coxa}
  - {name: leg2_femur_joint, follows: rm_femur, sign: -1}
  - {name: leg2_tibia_joint, follows: rm_tibia, sign: -1, offset_rad: 1.5707963}
  - {name: leg3_coxa_joint, follows: rr_coxa}
  - {name: leg3_femur_joint, follows: rr_femur, sign: -1}
  - {name: leg3_tibia_joint, follows: rr_tibia, sign: -1, offset_rad: 1.5707963}
  - {name: leg4_coxa_joint, follows: lr_coxa}
  - {name: leg4_femur_joint, follows: lr_femur, sign: -1}
  - {name: leg4_tibia_joint, follows: lr_tibia, sign: -1, offset_rad: 1.5707963}
  - {name: leg5_coxa_joint, follows: lm_coxa}
  - {name: leg5_femur_joint, follows: lm_femur, sign: -1}
  - {name: leg5_tibia_joint, follows: lm_tibia, sign: -1, offset_rad: 1.5707963}
  - {name: leg6_coxa_joint, follows: lf_coxa}
  - {name: leg6_femur_joint, follows: lf_femur, sign: -1}
  - {name: leg6_tibia_joint, follows: lf_tibia, sign: -1, offset_rad: 1.5707963}
