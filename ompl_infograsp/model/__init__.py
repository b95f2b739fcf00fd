"""The physical set-up: the robot (pinocchio model, sensors, hand posture), the scene (table + object), collision checking (coal), palm/sensor kinematics along a path, and where robot files live."""
