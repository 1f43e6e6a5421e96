"""Live views of a mission: observers of the mission core's action stream (no rclpy).

An observer has ``see(action)``, called by a driver (:func:`world_sim.mission.runner.run_mission`, the world
node) with every action of :class:`world_sim.mission.core.MissionCore` in order, and ``close(results)``,
called once when the mission is over. :class:`world_sim.live.foxglove.FoxgloveView` serves the mission over
the Foxglove WebSocket protocol.
"""
