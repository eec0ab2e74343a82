# Trajectory evaluation (TUM benchmark metrics) and the slam_eval executable.
rgbd_add_test(trajectory_eval_test
  SOURCES trajectory_eval_test.cpp trajectory_eval_reference_test.cpp
  LIBS rgbd_trajectory_eval
  LABELS unit QUICK)

# Runs the built slam_eval binary, so it must exist before the test runs.
rgbd_add_test(slam_eval_cli_test
  SOURCES slam_eval_cli_test.cpp
  LIBS rgbd_common
  LABELS unit QUICK)
add_dependencies(slam_eval_cli_test slam_eval)

# The SVG writer and slam_eval's figures (library level).
rgbd_add_test(eval_plots_test
  SOURCES eval_plots_test.cpp
  LIBS rgbd_eval_plots
  LABELS unit QUICK)
