site_name: odokit
site_description: Wheeled-robot odometry and its errors
strict: true
nav:
  - Home: index.md
  - Conventions: conventions.md
  - Theory: theory.md
  - Command line: cli.md
  - Calibrate your robot: calibration.md
  - Covariance for filters and factor graphs: filters.md
  - Kelly's general solution: kelly.md
  - Monte Carlo: montecarlo.md
  - When is first order enough?: first_order.md
  - "Chong & Kleeman tables reproduced": reproduce/chong_kleeman_1997.md
