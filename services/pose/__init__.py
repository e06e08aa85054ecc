"""pose: a human's body pose -> debounced commands (MediaPipe or simulator landmarks).

Modules
-------
* :mod:`services.pose.vocabulary` -- the named poses (``POSES``), pure per-frame
  classification of upper-body landmarks, the 0.5 s debounce, the pointing-ray target.
* :mod:`services.pose.skeleton` -- a 3D stick-figure body model: forward kinematics of a
  named pose, projection into MediaPipe-format landmarks, and the inverse (landmarks -> metres).
* :mod:`services.pose.backends` -- MediaPipe and simulator backends, both giving
  :class:`shared.messages.PoseLandmarks`.
* :mod:`services.pose.reader` -- the stateful pure core: landmarks in, HumanCommand out.
* :mod:`services.pose.service` -- ``waggle pose --robot ID``.
"""
