# A4-printable ChArUco board (27 x 18 cm, print landscape at 100 % scale): the default for rig
# calibration. Measure a printed square with a ruler and correct square_length/marker_length if
# the printer scaled it: the calibration's metric scale comes from these two numbers.
squares_x: 9
squares_y: 6
square_length: 0.030
marker_length: 0.022
dictionary: DICT_5X5_100
legacy_pattern: false
