"""The closed loop: references, feeds, policies, controllers, the recorder and its result.

:func:`~scenarios.loop.closed_loop.closed_loop` and
:func:`~scenarios.loop.closed_loop.run_scenario` step a plant (:mod:`scenarios.sim`) under a
policy fed by a learner; :mod:`.build` makes a scenario's runtime objects, :mod:`.controllers`
lists the controllers a user can compare, :mod:`.result` is a run's file format and
:mod:`.work` estimates a run's CPU before it starts.
"""
