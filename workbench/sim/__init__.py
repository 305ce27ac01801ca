"""The closed loop: integration, engine, scenarios, components, actuators, sensors,
environment, results, metrics.
"""
