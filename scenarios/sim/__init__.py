"""The simulated world: road zones, noise laws, the plant and moving obstacles.

What the robot lives in, independent of any controller: :mod:`.zones`, :mod:`.noise`,
:mod:`.plant` and :mod:`.traffic`.
"""
