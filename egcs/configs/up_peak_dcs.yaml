# The up_peak building and hour under destination control: each passenger keys their floor
# at the lobby panel and is given a car at once (estimated time to destination).
name: up_peak_dcs
building:
  floors: 11
  lobby: 1
  cars: 4
  floor_height_m: 3.3
  hall_calls: destination
car:
  capacity_kg: 1250
  capacity_persons: 16
  kinematics: trapezoid
  speed_mps: 1.6
  accel_mps2: 1.0
  door_time_s: 6.0
  transfer_time_s: 1.2
  start_floors: [1]
traffic:
  profile: up_peak
  start_s: 30600
  rate_per_5min: 12.0
  population_per_floor: 100
  duration_s: 3600
env:
  observation: group
  reward: system
  reward_scale: 0.01
  idle_max_s: 10.0
  end_s: 43200
  assigner: etd
