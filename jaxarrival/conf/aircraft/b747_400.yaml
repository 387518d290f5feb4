# Boeing 747-400 with four PW4056 engines (paper section IV.A, tables 1 and 2; docs/model.md section 5).
name: Boeing 747-400 (PW4056)
mass_kg: 260000.0          # constant over the arrival (paper IV.A)
wing_area_m2: 511.0        # reference area of the classic 747 simulation model; 541.2 is the published gross area
engines: 4
thrust_per_engine_min_lbf: 2000.0    # flight idle
thrust_per_engine_max_lbf: 56750.0   # PW4056 rated thrust
# NPD entered with the plain net thrust per engine (the paper's reading, the default here);
# corrected: with F_n/delta, as ECAC Doc 29 prescribes for the ANP "CNT" power parameter.
npd_thrust: plain
# Fuel flow: openap's fuel model of the b744 (openap has no PW4056 option for the b744: PW4062,
# the same engine family, is the nearest; docs/ANP_MODEL.md section 7).
openap_type: b744
openap_engine: PW4062
# Flap schedule and aerodynamics, from the clean configuration to the landing one.
# A node at indicated airspeed V belongs to the first configuration whose v_min_kt is below V;
# a node exactly at a switch speed belongs to the slower (more extended) configuration.
# C_L = cl_slope_per_deg * (alpha_deg + 2) + cl_offset;  C_D = cd[0] C_L^2 + cd[1] C_L + cd[2].
configurations:
  - name: flaps up, gear up
    v_max_kt: 250.0
    v_min_kt: 218.0
    cl_slope_per_deg: 0.075
    cl_offset: 0.025
    alpha_min_deg: 2.0
    alpha_max_deg: 8.5
    cd: [0.10370, -0.0454, 0.0233]
  - name: flaps 1
    v_max_kt: 218.0
    v_min_kt: 198.0
    cl_slope_per_deg: 0.100
    cl_offset: -0.200
    alpha_min_deg: 5.0
    alpha_max_deg: 10.5
    cd: [0.07180, -0.0307, 0.0299]
  - name: flaps 5
    v_max_kt: 198.0
    v_min_kt: 178.0
    cl_slope_per_deg: 0.095
    cl_offset: -0.065
    alpha_min_deg: 5.0
    alpha_max_deg: 12.0
    cd: [0.05710, -0.0129, 0.0344]
  - name: flaps 10
    v_max_kt: 178.0
    v_min_kt: 158.0
    cl_slope_per_deg: 0.0975
    cl_offset: 0.035
    alpha_min_deg: 4.0
    alpha_max_deg: 13.5
    cd: [0.07260, -0.0424, 0.0463]
  - name: flaps 20, gear down
    v_max_kt: 158.0
    v_min_kt: 148.0
    cl_slope_per_deg: 0.100
    cl_offset: 0.250
    alpha_min_deg: 2.5
    alpha_max_deg: 13.5
    cd: [0.04696, -0.0112, 0.0723]
