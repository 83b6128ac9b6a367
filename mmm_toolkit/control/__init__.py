"""Control: the robot's policies, the model-based controller and its baselines."""
