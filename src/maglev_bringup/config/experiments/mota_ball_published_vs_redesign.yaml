# Seed 002: the published design (computed on the printed linear model, whose a21 = g/x0
# lacks the factor 2 of the derivative of eq. 10) against the redesign on the correct
# linearisation, both on the nonlinear plant of eq. 10 with the barrier sensor.  The seed
# reports its design meeting the specifications (in a linear simulation).
name: mota_ball_published_vs_redesign
description: Seed 002 state feedback + observer, published gains vs the redesign, nonlinear ball
scenario: mota_ball_redesign
runs:
  - label: published (printed linearisation)
    controllers: mota_ball_published
    seed: {stable: true}
  - label: redesign (exact linearisation)
    controllers: mota_ball_redesign
