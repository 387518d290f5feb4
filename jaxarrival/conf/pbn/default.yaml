# From the optimum to a PBN procedure (jaxarrival/procedure; docs/procedures.md): TF and RF legs
# between fly-by waypoints, altitude and speed constraints at the fixes, the procedure re-flown
# and evaluated with the same model. Every optimisation writes RUN_DIR/procedure/ (its summary
# in result.json's "procedure") unless enabled is false; `python -m jaxarrival.procedure RUN_DIR
# [pbn.KEY=VALUE]` writes it for any run directory later (the run's model, these settings).
enabled: true
tolerance_nm: 0.1      # the largest cross-track deviation from the optimum (1 NM = 1 852 m); the
                       # RNP 0.1-0.3 of RNP AR approaches bound the total system error, so 0.1 NM
                       # keeps the path definition error well inside the tightest
max_turns: 8           # the most RF legs tried (legs = 2 x turns + 1)
bank_max_deg: null     # the RF radius's bank limit; null: the model's (constraints.bank_max_deg,
                       # 25 deg, PANS-OPS vol. II part III 2.1.2.4: approach phases; a
                       # departure's by height, 15/20/25 deg)
tailwind_kt: 0.0       # wind allowance in the RF radius (V_g + V_w)^2 / (g tan phi); the model
                       # has no wind, so 0 (PANS-OPS protects with the ICAO standard wind; a
                       # designer adds it here: 2 h + 47 kt, h in thousands of feet)
roll_time_s: 5.0       # the shortest TF leg, as seconds at its ground speed: the roll-out and
                       # roll-in between two turns (PANS-OPS vol. II part III section 2
                       # chapter 1, minimum stabilisation distance beyond r tan(A/2))
max_turn_deg: 120.0    # the largest turn at one waypoint (PANS-OPS: fly-by turns up to 120 deg)
altitude_window_ft: 300.0  # each intermediate fix: a WINDOW from the optimum's height less this
                       # (rounded down to 100 ft) to it plus this (rounded up); 0: AT the
                       # optimum's height to the nearest 100 ft
speed_step_kt: 5.0     # speed constraints AT OR BELOW the optimum's speed rounded up to this
vertical: flyable      # the re-flown height and speed: flyable (the optimum's at the same fraction of
                       # the way, changed as little as makes every node flyable and keeps every
                       # fix's window and speed limit), optimum (the optimum's unchanged: what the
                       # legs alone cost, often a little below idle thrust) or constraints (PCHIP
                       # through the fixes' values alone; may fail where the cubic's slope
                       # vanishes: one line, exit 2)
name_prefix: JA        # fix names: JA00, JA01, ... (five characters, as ICAO names fixes)
paper_frame:           # where legs.geojson, procedure.kml and map.html draw a procedure of the paper's
                       # frame, which is no place on Earth: its threshold at 0 N 0 E by default
                       # (GIS's mark for "no real place"), its x axis toward course_true_deg (90:
                       # east, so y, to the left, is north and the map reads as the paper's figures),
                       # heights above the threshold as altitudes (elevation 0). An azimuthal
                       # equidistant projection at the threshold: shapes and lengths are the
                       # frame's to 1 part in 10^5 within 50 km. waypoints.csv stays in the frame
  latitude_deg: 0.0
  longitude_deg: 0.0
  course_true_deg: 90.0
