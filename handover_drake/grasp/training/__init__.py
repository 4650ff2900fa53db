"""Training the grasp classifier: synthetic grasps, datasets and the paper's MLP protocol."""
