"""The grasp: pre-grasp goal by IK, the reach-in and finger closing (``pregrasp``), and the grasp criterion (``quality``)."""
