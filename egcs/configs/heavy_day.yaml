# A busy tower day for speed work, sized like Baidu LiftSim's default building:
# 10 floors, 4 cars, trapezoid kinematics, about 13,000 trips.
name: heavy_day
building:
  floors: 10
  lobby: 1
  cars: 4
  floor_height_m: 4.0
car:
  capacity_kg: 1600
  kinematics: trapezoid
  speed_mps: 2.0
  accel_mps2: 1.0
  door_time_s: 5.0
  transfer_time_s: 1.0
  start_floors: [1]
traffic:
  profile: three_peak
  start_s: 27000
  workers_per_car: 650
env:
  observation: group
  reward: system
  reward_scale: 0.01
  idle_max_s: 10.0
  end_s: 86400
