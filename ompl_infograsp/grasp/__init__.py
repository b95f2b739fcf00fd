"""The grasp: its options (``options``), arm IK to a palm target (``ik``), the pre-grasp goal and reach-in (``pregrasp``), closing the fingers (``closing``) and the grasp criterion (``quality``)."""
