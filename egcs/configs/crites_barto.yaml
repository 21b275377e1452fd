# Crites & Barto (1996): 10 floors, 4 cars of 20 persons, down-peak hour (their rates).
name: crites_barto
building:
  floors: 10
  lobby: 1
  cars: 4
  floor_height_m: 4.0
car:
  capacity_kg: 3000
  capacity_persons: 20
  kinematics: constant
  floor_time_s: 1.45
  door_time_s: 7.19
  transfer_time_s: 1.0
  turn_time_s: 1.0
  start_floors: [1]
traffic:
  profile: down_peak
  start_s: 59400
  rates_per_5min: [1, 2, 4, 4, 18, 12, 8, 7, 18, 5, 3, 2]
  lobby_up_per_min: 0
  interfloor_fraction: 0.0
env:
  observation: group
  reward: squared_waiting
  reward_scale: 0.0001
  idle_max_s: 10.0
  end_s: 68400
