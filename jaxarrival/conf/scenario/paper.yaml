# The paper's arrival (eqs. 22-23; docs/model.md section 1). Runway frame: origin at the threshold,
# x along the runway in the landing direction, y to the left, h up.
initial:
  x_m: -57869.0
  y_m: 12000.0
  h_ft: 10000.0
  v_kt: 250.0
final:
  x_m: -11341.0
  y_m: 0.0
  # The paper prints h_f = 0 ft, which would put the aircraft on the ground 11.3 km before the
  # threshold. 11.341 km is where a 3 deg glide slope with a 50 ft threshold crossing height passes
  # 2 000 ft (tan 3 deg * 11 341 m + 15.24 m = 609.6 m), the usual glide-slope intercept, and 148 kt
  # with flaps 20 and gear down is the state in which an aircraft joins it.
  h_ft: 2000.0
  v_kt: 148.0
