# A small swarm for running the nodes on their own (README, "Running nodes on their own"). Each node
# reads its own section and the /** one, as ROS does; the world reads the same from
# `swarmnav run --scenario swarm.yaml`. Give each sensor its id on the command line:
#   ros2 run sensor_agent sensor_agent --ros-args --params-file swarm.yaml -p sensor_id:=3
/**:
  ros__parameters:
    # What the world, the sensors and the robot must agree on.
    theta: 0.02
    d_bar: 6              # the sensors' degree bound; a sensor with another one is refused by the world
    sensor_range: 50.0
    robust: false
world_sim:
  ros__parameters:
    seed: 1
    n_sensors: 12         # start sensor_id 0 .. 11
    area_width: 200.0
    area_height: 200.0
    target: [150.0, 130.0]
    robot_range: 150.0
    max_epochs: 300
    lockstep: true        # every epoch waits for every sensor (what `swarmnav launch --lockstep` does)
    detect_in_rx: true    # the default: each epoch's detection inside the rx; false adds a detect topic per sensor
    discovery_timeout: -1.0   # the default, auto: give up after max(60, N/10) s without a new sensor; 0 = never
    dead_after: -1.0      # the default, auto: max(10, N/100, 3 x the median epoch) s of silence; 0 = never
    out: results.json
robot_navigator:
  ros__parameters:
    seed: 1
    bounds: [0.0, 0.0, 200.0, 200.0]   # the world's area, in the robot's odometry frame
    robot_range: 150.0
sensor_agent:
  ros__parameters:
    gossip: biased
    weighting: beta
