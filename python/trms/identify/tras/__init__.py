"""The paper's §3.5 calibration on the Inteco TRAS logs: each subsystem "treated in an isolated
and simplified mode of operation", fitted by output error (:func:`trms.identify.fitting.fit`).

* :mod:`~trms.identify.tras.experiments` -- a measured response and the C core run that should
  reproduce it (:class:`Experiment`), free-response segments, the joint refit;
* :mod:`~trms.identify.tras.rotor` -- rotor speed steps (``I, f_v``, and ``k_u`` for a PWM input);
* :mod:`~trms.identify.tras.pitch` and :mod:`~trms.identify.tras.yaw` -- the 1-DOF free responses;
* :mod:`~trms.identify.tras.decay` -- period and decrement against amplitude, no fit;
* :mod:`~trms.identify.tras.candidates` -- pitch effects compared on a held-out segment;
* :mod:`~trms.identify.tras.thrust` -- the static thrust characteristic (paper Fig. 8);
* :mod:`~trms.identify.tras.calibration` -- :func:`calibrate_tras`, all of it on the shared logs.
"""
