# The plant model of hydraulic_ros in ROS 2 parameter-file layout, for every node of the graph that
# simulates or models the plant (plant_sim: the true plant; smc_controller, friction_estimator: their
# model); the "/**" section matches them in any namespace:
#   ros2 run hydraulic_ros smc_controller --ros-args --params-file config/hydraulic_ros.yaml
#   ros2 param load /hydraulic/smc_controller config/hydraulic_ros.yaml
# SI units throughout, pressures gauge. Floats are written as YAML reads them as floats
# (1.0e+4, not 1.0e4: PyYAML and `ros2 param load` read "1.0e4" as a string).
# Sources: "thesis" = Wondimu 2006, "design" = docs/design/plant_model.md.
/**:
  ros__parameters:
    # --- cylinder (thesis table 2.1) ---
    bore_diameter: 0.0381        # m, table 2.1
    rod_diameter: 0.015875       # m, table 2.1
    stroke: 0.1524               # m, table 2.1 (L)
    mass: 0.5                    # kg, piston and rod, table 2.1
    gravity: 9.81                # m/s^2
    dead_volume_1: 2.0e-5        # m^3, cap-side hoses and ports; assumed (not in the thesis), docs/design/plant_model.md
    dead_volume_2: 2.0e-5        # m^3, rod-side hoses and ports; assumed (not in the thesis), docs/design/plant_model.md
    # --- fluid and valve (thesis chapter III) ---
    beta: 1.816e+6               # Pa, effective bulk modulus identified in thesis 3.5 (soft hoses, air)
    Cv: 2.863e-9                 # m^3/(s V sqrt(Pa)), thesis 3.5 (unit printed there as m^2/..., erratum)
    supply_pressure: 1.37895e+6  # Pa, 200 psi, thesis 2.5
    tank_pressure: 0.0           # Pa, thesis 3.5
    tau: 5.6e-4                  # s, valve time constant, thesis 3.2.1 (eq. 3.2)
    tau_d: 5.0e-4                # s, valve delay as a Pade lag, thesis 3.2.1 (eq. 3.5-3.6)
    u_max: 10.0                  # V, valve input range, thesis table 2.2
    dP0: 1.0e+3                  # Pa, square-root regularisation of the orifice law, numerical (docs/design/plant_model.md)
    # --- LuGre friction (thesis chapter V) ---
    alpha0: 89.0                 # N, Coulomb friction, table 5.1
    alpha1: 184.0                # N, Stribeck friction, table 5.1
    alpha2: 920.0                # N s/m, viscous coefficient, table 5.1
    v_s: 5.8e-3                  # m/s, Stribeck velocity, table 5.1
    sigma0: 4.0e+4               # N/m, bristle stiffness, thesis 5.3
    sigma1: 1.0e+4               # N s/m, bristle damping, thesis 5.4 (range 1.64e3 .. 8e5 in 5.3)
    # --- end stops (assumed, design page) ---
    k_stop: 1.0e+7               # N/m
    c_stop: 1.0e+3               # N s/m
