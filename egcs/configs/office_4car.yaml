# The paper's office and traffic rule with a group of 4 cars (800 workers).
name: office_4car
building:
  floors: 8
  lobby: 1
  cars: 4
  floor_height_m: 4.5
car:
  capacity_kg: 1500
  kinematics: constant
  floor_time_s: 5.0
  door_time_s: 15.0
  start_floors: [1]
traffic:
  profile: three_peak
  start_s: 27000
  workers_per_car: 200
env:
  observation: group
  reward: system
  idle_max_s: 10.0
  end_s: 86400
