"""Micro-benchmarks behind ``tdhl bench``: every number is a ratio or rate measured in one run.

Keys (sim, LAEL): ``bare_physics_steps_per_s`` (plain ``pybullet.stepSimulation`` on the scene's
client), ``world_physics_steps_per_s`` (through :meth:`World.step` with the robot's hook
registered), their ratio ``world_over_bare``, ``world_ff_physics_steps_per_s`` (with the
inverse-dynamics feed-forward torques re-applied every step), ``ik_dls_us`` / ``ik_pybullet_us``
(one IK solve near the current configuration) and ``lael_tick_us`` (one control tick's compute).

Keys (tactile, :mod:`tdhl.experiments.bench.tactile`): ``pad_frame_us`` (one 32×32 pad frame,
analytic), ``raytest_pad_frame_us`` / ``tinyrenderer_pad_frame_us`` (the same frame from
``rayTestBatch`` / a TinyRenderer depth image), ``tactile_tick_us`` (a full suite tick while
holding a 40 mm cube that covers both pads) with the ``physics_tick_us`` of those steps and
their ratio; the same three with ``_sphere`` for a 20 mm sphere (light contact: cheap physics);
``loop_*`` the cost of one full control tick (LAEL, physics + suite, read, features) in free space.

Keys (flat env, :mod:`tdhl.experiments.bench.env`): ``flat_env_steps_per_s`` (control steps per
second of the flat GraspPlace env's own time — its ``step`` and ``reset`` calls, default
disturbances, all sensors and features on), ``flat_env_physics_ratio`` (the fraction of that
time spent in ``stepSimulation``, i.e. physics steps per env second divided by bare physics
steps per second on the same states), ``flat_env_physics_ceiling_steps_per_s`` (the control
rate a zero-overhead env would reach: bare physics rate / physics steps per control step) and
``flat_env_driver_us_per_step`` (the scripted driver's own time, left out of the two rates;
physics is every ``stepSimulation`` call of the env, the settling of the fresh server a reset
builds included, and physics steps count each call's sub-steps);
``reset_s_<task>`` (mean wall seconds of one ``reset`` of each task's flat env after a first: a
freshly built physics server per episode).

Keys (agent, :mod:`tdhl.experiments.bench.agent`): ``loop_latency_p50_ms`` /
``loop_latency_p99_ms`` — one tactile frame → features → fusion → option decision, one core;
``lael_tracking_error_mean_mm`` / ``_p95_mm`` — the LAEL's Cartesian tracking error in scripted
GraspPlace episodes; ``lael_biased_servo_error_residual_{off,on}_mm`` — settled TCP error
driving a biased servo without / with the learnable residual Φ*; ``hpdl_forward_torch_us`` /
``hpdl_forward_numpy_us`` — one decision's network forward in torch and in its numpy twin.

:func:`run_bench` (in :mod:`~tdhl.experiments.bench.run`) gathers every key; the shared timing
helper is :func:`~tdhl.experiments.bench.timing.median_us`.
"""

from tdhl.experiments.bench.run import run_bench as run_bench
