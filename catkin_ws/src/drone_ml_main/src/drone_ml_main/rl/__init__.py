"""The target-order reinforcement-learning task (thesis 5.2, 7.1.2): rewards and observation, the fast and the ROS
environments, policies, training, evaluation, benchmarks and the travel-time model of the fast environment.
"""
