# The seed paper's building: one car, 8 floors, 200 workers, a three-peak office day.
name: paper
building:
  floors: 8
  lobby: 1
  cars: 1
  floor_height_m: 4.5
car:
  capacity_kg: 1500
  capacity_persons: null
  kinematics: constant
  floor_time_s: 5.0
  speed_mps: null
  accel_mps2: null
  door_time_s: 15.0
  transfer_time_s: 0.0
  turn_time_s: 0.0
  start_floors: [1]
traffic:
  profile: three_peak
  start_s: 27000
  workers_per_car: 200
  patience_s: null
env:
  observation: paper
  reward: system
  reward_scale: 1.0
  idle_max_s: 10.0
  end_s: 86400
  illegal_action: noop
