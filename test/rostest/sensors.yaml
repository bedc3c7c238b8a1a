# the sensors list of a correction.launch example (also loaded by the launch file check)
sensors:
  - {frame: polhemus_station_1}
  - {frame: polhemus_station_2, output_frame: hand}
