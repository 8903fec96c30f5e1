"""Closed-loop simulation: compiled kernels, settings, and the result object.

**Packed arrays.** The compiled kernels take flat float arrays ("packs"), each laid
out by one declaration that its module states once (the offsets come from there,
never counted by hand). Their argument names keep one meaning throughout:

| name | what it holds | laid out by |
| --- | --- | --- |
| ``x`` | a run's state: q, dq, the controller state, the index integrals, the drive's state | `layout.STATE`, `layout.state_layout` |
| ``out`` | the output rows: t, the signals, the integrals, the controller state, then the measurement chain's and the motors' columns | `layout.ROW`, `layout.row_layout`, `layout.extra_layout` |
| ``stats`` | a run's statistics | `kernel.STATS` |
| ``cp`` | the controller pack: head, the controller's own arm model, torque limits, model schedule, gains | `smcarm.control.base`; gains at the offsets `smcarm.control.gains` declares |
| ``pp`` | the plant pack: the plant's arm model, or a schedule of models switched by payload events | `smcarm.Arm.pack`, `model.arm_dynamics.plant_at` |
| ``mp`` | one arm model, the one in force (but in `sensors` and `smcarm.deploy`: the measurement pack, ``noise`` below) | `model.arm_dynamics`, `model.rbda` |
| ``fp`` | the plant's friction | `smcarm.model.friction` |
| ``dp`` | the plant's disturbance | `smcarm.model.disturbance` |
| ``rp`` | the reference: kind, n, parameters | `smcarm.control.references` |
| ``noise`` | the measurement pack: the noise, then the measurement chain (head, quantisation steps, the estimator's pack) | `settings.NOISE_PACK`, `sensors.CHAIN`, `sensors.measurement_pack` |
| ``ep``, ``es`` | an estimator's pack, and its state and scratch | `estimators.PACK_HEAD`, `EKF_PACK`; `DIFFERENCE_STATE`, `EKF_STATE` |
| ``dv``, ``ds`` | the drive (motors) pack (`drive.OFF`: none), and the drive's part of the state | `drive`, `layout.DRIVE_STATE` |
| ``work`` | a run's work array | `kernel.CONTINUOUS_WORK`, `kernel.SAMPLED_WORK` |
| ``buf`` | a `smcarm.DiscreteController`'s work array | `smcarm.deploy.BUFFER` |
| ``sw`` | a run's scratch; in it ``cw``, the controller's work (``w`` in a controller's step), and ``aw``, the arm's | `kernel.SCRATCH`, `model.arm_dynamics.work_size` |
| ``dw`` | the motors' scratch | `kernel.MOTOR_WORK` |
| ``ref`` | the reference at t: joint vectors q_d, dq_d, ddq_d (3n) | `smcarm.control.base` |
| ``u`` | the controller's output: joint vectors tau, F̂, s (3n) | `smcarm.control.base` |
| ``z``, ``dz`` | the controller state and its derivative | the controller's `state_size` |

Every layout comes from `smcarm._packing`, the one place where starts are counted. A
pack whose blocks start at a n + b (per-joint and scalar entries) declares (name, per
joint, scalar) triples and reads the starts as constants (`starts`; the index with
`joint_at`, or `at`, which adds the controller-state count, for the state and the
row), and is built by `pack`: the controllers' gains, the friction, disturbance,
reference and EKF packs, the arm's chain. A work array whose block sizes are known
at run time declares their names in order, with a kernel giving their sizes, and
takes its views with `block` at named indices (e.g. ``block(sw, scratch_sizes(n, nc),
SW_REF)``).
"""
