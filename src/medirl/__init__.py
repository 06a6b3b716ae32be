"""medirl: Maximum Entropy Deep Inverse Reinforcement Learning for pedestrian forecasting."""

__version__ = "0.1.0"
