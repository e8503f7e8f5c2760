"""walking package: footstep planning, ZMP preview-control pattern generation, analytic LIPM.

Main entry points::

    from walking.parameters import WalkingParameters
    from walking.footsteps import plan_footsteps, Footstep, FootstepPlan
    from walking.pattern import generate_walk
    from walking.trajectory import WalkingTrajectory, SupportPhase
    from walking.scenarios import paper_scenario, random_room
"""
