# Seed 000: the three PID tunings of Table 7 on the nonlinear beam, small-signal step
# (+0.1 mrad at 1 s from 0.001 rad).  The seed's linear results: tuning 1 T_r 10.2 s,
# T_s 19.3 s, M_p 0; tuning 2 0.06 s, 1.66 s, 51.5 %; tuning 3 0.036 s, 0.86 s, 10.6 %.
name: rabelo_beam_tunings
description: Seed 000 PID tunings 1-3 on the nonlinear beam (small step)
scenario: rabelo_beam_small_step
runs:
  - label: tuning 1 (Z-N)
    controllers: rabelo_beam_pid_1
    seed: {stable: true}
  - label: tuning 2
    controllers: rabelo_beam_pid_2
    seed: {stable: true}
  - label: tuning 3
    controllers: rabelo_beam_pid_3
    seed: {stable: true}
