"""ompl_infograsp: exploratory reach-to-grasp planning under object-pose uncertainty.

Implements the planner of "Exploratory reach-to-grasp trajectories for uncertain object poses":
an information-gain cost (Eqs. 1-3) as an OMPL ``OptimizationObjective``, searched by OMPL's own
PRM / PRM*, with pinocchio kinematics and coal geometry.
"""

__version__ = "0.1.0"
