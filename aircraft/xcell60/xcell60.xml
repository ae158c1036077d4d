<?xml version="1.0"?>
<!--
  X-Cell 60SE small helicopter for heli-cosim (written for this project).

  JSBSim units: ft, slug, lbf, inch for locations (structural frame: x aft,
  y right, z up; the CG is the origin). Every value with its SI origin and
  source is in README.md.

  Structure:
  - main rotor: FGRotor (thrust, inflow with its lag, torque, H-force, side
    force) at constant speed (ExternalRPM, 167 rad/s). Its cyclic inputs stay
    at zero and its hinge offset is zero, so FGRotor neither tilts the thrust
    nor makes a hub moment;
  - tip-path-plane flapping a1 (longitudinal, positive = disc tilted aft) and
    b1 (lateral, positive = disc tilted right) are first-order FCS states
      a1' = -q - a1/tau + (A_lon/tau) delta_lon
      b1' = -p - b1/tau + (B_lat/tau) delta_lat
    integrated exactly for a zero-order hold over one frame. The rotor
    thrust vector is tilted by (a1, b1) at the hub (external forces) and the
    hub spring K_beta adds a moment K_beta*(a1, b1);
  - tail rotor: FGRotor, TAIL control map, geared to the main rotor;
  - fuselage flat-plate drag, horizontal tail and vertical fin lift as
    external forces at their locations.
-->
<fdm_config name="xcell60" version="2.0" release="ALPHA">
  <fileheader>
    <author> heli-cosim </author>
    <filecreationdate> 2026-12-13 </filecreationdate>
    <description> X-Cell 60SE model helicopter with first-order tip-path-plane flapping. </description>
  </fileheader>

  <metrics>
    <!-- Reference values required by JSBSim; no coefficient uses them. -->
    <wingarea unit="FT2">  20.31 </wingarea>  <!-- rotor disc, pi R^2 = 1.887 m^2 -->
    <wingspan unit="FT">    5.085 </wingspan> <!-- rotor diameter -->
    <chord unit="FT">       0.197 </chord>    <!-- blade chord -->
    <location name="AERORP" unit="IN"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
    <location name="VRP" unit="IN"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </metrics>

  <mass_balance>
    <ixx unit="SLUG*FT2"> 0.132761 </ixx>  <!-- 0.18 kg m^2 -->
    <iyy unit="SLUG*FT2"> 0.250771 </iyy>  <!-- 0.34 kg m^2 -->
    <izz unit="SLUG*FT2"> 0.206517 </izz>  <!-- 0.28 kg m^2 -->
    <ixz unit="SLUG*FT2"> 0.0 </ixz>
    <emptywt unit="LBS"> 18.0779 </emptywt>  <!-- 8.2 kg -->
    <location name="CG" unit="IN"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </mass_balance>

  <ground_reactions>
    <!-- Skids 0.30 m below the CG, 0.25 m fore/aft, 0.15 m left/right; only
         touched when flying into the ground. -->
    <contact type="BOGEY" name="skid-front-left">
      <location unit="IN"> <x> -9.84 </x> <y> -5.91 </y> <z> -11.81 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.6 </dynamic_friction> <rolling_friction> 0.6 </rolling_friction>
      <spring_coeff unit="LBS/FT"> 200.0 </spring_coeff> <damping_coeff unit="LBS/FT/SEC"> 20.0 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer> <brake_group> NONE </brake_group> <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="skid-front-right">
      <location unit="IN"> <x> -9.84 </x> <y> 5.91 </y> <z> -11.81 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.6 </dynamic_friction> <rolling_friction> 0.6 </rolling_friction>
      <spring_coeff unit="LBS/FT"> 200.0 </spring_coeff> <damping_coeff unit="LBS/FT/SEC"> 20.0 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer> <brake_group> NONE </brake_group> <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="skid-rear-left">
      <location unit="IN"> <x> 9.84 </x> <y> -5.91 </y> <z> -11.81 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.6 </dynamic_friction> <rolling_friction> 0.6 </rolling_friction>
      <spring_coeff unit="LBS/FT"> 200.0 </spring_coeff> <damping_coeff unit="LBS/FT/SEC"> 20.0 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer> <brake_group> NONE </brake_group> <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="skid-rear-right">
      <location unit="IN"> <x> 9.84 </x> <y> 5.91 </y> <z> -11.81 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.6 </dynamic_friction> <rolling_friction> 0.6 </rolling_friction>
      <spring_coeff unit="LBS/FT"> 200.0 </spring_coeff> <damping_coeff unit="LBS/FT/SEC"> 20.0 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer> <brake_group> NONE </brake_group> <retractable> 0 </retractable>
    </contact>
  </ground_reactions>

  <propulsion>
    <engine file="xcell60_motor">
      <thruster file="xcell60_main_rotor">
        <location unit="IN"> <x> 0.0 </x> <y> 0.0 </y> <z> 9.252 </z> </location> <!-- hub 0.235 m above CG -->
        <orient unit="DEG"> <roll> 0.0 </roll> <pitch> 90.0 </pitch> <yaw> 0.0 </yaw> </orient>
        <sense> -1 </sense> <!-- clockwise seen from above -->
      </thruster>
    </engine>
    <engine file="xcell60_motor">
      <thruster file="xcell60_tail_rotor">
        <location unit="IN"> <x> 35.827 </x> <y> 0.0 </y> <z> 3.150 </z> </location> <!-- 0.91 m aft, 0.08 m up -->
        <orient unit="DEG"> <roll> 0.0 </roll> <pitch> 0.0 </pitch> <yaw> 90.0 </yaw> </orient>
        <sense> 1 </sense>
      </thruster>
    </engine>
  </propulsion>

  <flight_control name="xcell60 controls">
    <!-- Commands, written by the host every frame (rad). -->
    <property value="0"> fcs/delta-coll-rad </property>
    <property value="0"> fcs/delta-lon-rad </property>
    <property value="0"> fcs/delta-lat-rad </property>
    <property value="0"> fcs/delta-ped-rad </property>
    <!-- Flapping states (rad); the host may set them (reset, trim). -->
    <property value="0"> fcs/a1-rad </property>
    <property value="0"> fcs/b1-rad </property>
    <!-- Flapping model constants. -->
    <property value="0.119760479"> fcs/flap-tau-s </property>  <!-- 1/8.35 s -->
    <property value="4.2"> fcs/flap-a-lon </property>          <!-- rad/rad -->
    <property value="4.2"> fcs/flap-b-lat </property>          <!-- rad/rad -->

    <channel name="rotor drive and pitch">
      <fcs_function name="fcs/rotor-rpm-cmd">
        <function> <value> 1594.7325 </value> </function> <!-- 167 rad/s -->
        <output> propulsion/engine[0]/x-rpm-dict </output>
      </fcs_function>
      <fcs_function name="fcs/main-collective-rad">
        <function> <property> fcs/delta-coll-rad </property> </function>
        <output> propulsion/engine[0]/collective-ctrl-rad </output>
      </fcs_function>
      <fcs_function name="fcs/tail-collective-rad">
        <function> <property> fcs/delta-ped-rad </property> </function>
        <output> propulsion/engine[1]/antitorque-ctrl-rad </output>
      </fcs_function>
    </channel>

    <channel name="tip-path-plane flapping">
      <!-- Quasi-steady targets: the value each flapping angle relaxes to,
           A_lon delta_lon - tau q and B_lat delta_lat - tau p. -->
      <fcs_function name="fcs/a1-target-rad">
        <function>
          <difference>
            <product> <property> fcs/flap-a-lon </property> <property> fcs/delta-lon-rad </property> </product>
            <product> <property> fcs/flap-tau-s </property> <property> velocities/q-rad_sec </property> </product>
          </difference>
        </function>
      </fcs_function>
      <fcs_function name="fcs/b1-target-rad">
        <function>
          <difference>
            <product> <property> fcs/flap-b-lat </property> <property> fcs/delta-lat-rad </property> </product>
            <product> <property> fcs/flap-tau-s </property> <property> velocities/p-rad_sec </property> </product>
          </difference>
        </function>
      </fcs_function>
      <!-- Derivatives at the current state (read by the host's linearization). -->
      <fcs_function name="fcs/a1dot-rad_sec">
        <function>
          <quotient>
            <difference> <property> fcs/a1-target-rad </property> <property> fcs/a1-rad </property> </difference>
            <property> fcs/flap-tau-s </property>
          </quotient>
        </function>
      </fcs_function>
      <fcs_function name="fcs/b1dot-rad_sec">
        <function>
          <quotient>
            <difference> <property> fcs/b1-target-rad </property> <property> fcs/b1-rad </property> </difference>
            <property> fcs/flap-tau-s </property>
          </quotient>
        </function>
      </fcs_function>
      <!-- One-frame decay factor exp(-dt/tau); dt is 0 while integration is
           suspended, so the flapping states hold during inflow settling. -->
      <fcs_function name="fcs/flap-decay">
        <function>
          <exp> <quotient>
            <product> <value> -1.0 </value> <property> simulation/dt </property> </product>
            <property> fcs/flap-tau-s </property>
          </quotient> </exp>
        </function>
      </fcs_function>
      <!-- Exact zero-order-hold update: x += (1 - decay) (target - x). -->
      <fcs_function name="fcs/a1-update">
        <function>
          <sum>
            <property> fcs/a1-rad </property>
            <product>
              <difference> <value> 1.0 </value> <property> fcs/flap-decay </property> </difference>
              <difference> <property> fcs/a1-target-rad </property> <property> fcs/a1-rad </property> </difference>
            </product>
          </sum>
        </function>
        <output> fcs/a1-rad </output>
      </fcs_function>
      <fcs_function name="fcs/b1-update">
        <function>
          <sum>
            <property> fcs/b1-rad </property>
            <product>
              <difference> <value> 1.0 </value> <property> fcs/flap-decay </property> </difference>
              <difference> <property> fcs/b1-target-rad </property> <property> fcs/b1-rad </property> </difference>
            </product>
          </sum>
        </function>
        <output> fcs/b1-rad </output>
      </fcs_function>
    </channel>
  </flight_control>

  <aerodynamics>
    <!-- Fuselage flat-plate drag, -1/2 rho S v|v| per body axis, acting at
         the CG (AERORP). S = 0.10 / 0.22 / 0.15 m^2 = 1.0764 / 2.3681 /
         1.6146 ft^2; the constants below are S/2. The rotor wake on the
         fuselage is not modelled. -->
    <axis name="X">
      <function name="aero/fuselage-x-lbs">
        <product> <value> -0.5382 </value> <property> atmosphere/rho-slugs_ft3 </property>
          <property> velocities/u-aero-fps </property> <abs> <property> velocities/u-aero-fps </property> </abs> </product>
      </function>
    </axis>
    <axis name="Y">
      <function name="aero/fuselage-y-lbs">
        <product> <value> -1.18403 </value> <property> atmosphere/rho-slugs_ft3 </property>
          <property> velocities/v-aero-fps </property> <abs> <property> velocities/v-aero-fps </property> </abs> </product>
      </function>
    </axis>
    <axis name="Z">
      <function name="aero/fuselage-z-lbs">
        <product> <value> -0.80729 </value> <property> atmosphere/rho-slugs_ft3 </property>
          <property> velocities/w-aero-fps </property> <abs> <property> velocities/w-aero-fps </property> </abs> </product>
      </function>
    </axis>
  </aerodynamics>

  <external_reactions>
    <!-- Tip-path-plane tilt: FGRotor's thrust T acts along -z body at the
         hub; tilting it by (a1, b1) adds T*(-sin a1 cos b1, sin b1,
         1 - cos a1 cos b1) at the hub. The hub location makes the T*h
         moment; K_beta = 54 N m/rad = 39.828 lbf ft/rad is the hub spring. -->
    <force name="tpp-x" frame="BODY">
      <location unit="IN"> <x> 0 </x> <y> 0 </y> <z> 9.252 </z> </location>
      <direction> <x> 1 </x> <y> 0 </y> <z> 0 </z> </direction>
      <function>
        <product> <value> -1.0 </value> <property> propulsion/engine[0]/thrust-lbs </property>
          <sin> <property> fcs/a1-rad </property> </sin> <cos> <property> fcs/b1-rad </property> </cos> </product>
      </function>
    </force>
    <force name="tpp-y" frame="BODY">
      <location unit="IN"> <x> 0 </x> <y> 0 </y> <z> 9.252 </z> </location>
      <direction> <x> 0 </x> <y> 1 </y> <z> 0 </z> </direction>
      <function>
        <product> <property> propulsion/engine[0]/thrust-lbs </property> <sin> <property> fcs/b1-rad </property> </sin> </product>
      </function>
    </force>
    <force name="tpp-z" frame="BODY">
      <location unit="IN"> <x> 0 </x> <y> 0 </y> <z> 9.252 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> 1 </z> </direction>
      <function>
        <product> <property> propulsion/engine[0]/thrust-lbs </property>
          <difference> <value> 1.0 </value>
            <product> <cos> <property> fcs/a1-rad </property> </cos> <cos> <property> fcs/b1-rad </property> </cos> </product>
          </difference>
        </product>
      </function>
    </force>
    <moment name="hub-spring-pitch" frame="BODY">
      <direction> <x> 0 </x> <y> 1 </y> <z> 0 </z> </direction>
      <function> <product> <value> 39.828 </value> <property> fcs/a1-rad </property> </product> </function>
    </moment>
    <moment name="hub-spring-roll" frame="BODY">
      <direction> <x> 1 </x> <y> 0 </y> <z> 0 </z> </direction>
      <function> <product> <value> 39.828 </value> <property> fcs/b1-rad </property> </product> </function>
    </moment>

    <!-- Horizontal tail, 0.71 m aft: Z = -1/2 rho S CLa |u| (w + q l).
         S = 0.01 m^2 = 0.10764 ft^2, CLa = 3.0 /rad, l = 2.3294 ft. -->
    <force name="htail-z" frame="BODY">
      <location unit="IN"> <x> 27.953 </x> <y> 0 </y> <z> 0 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> 1 </z> </direction>
      <function> <product> <value> -0.16146 </value> <property> atmosphere/rho-slugs_ft3 </property>
        <abs> <property> velocities/u-aero-fps </property> </abs>
        <sum> <property> velocities/w-aero-fps </property>
          <product> <value> 2.3294 </value> <property> velocities/q-aero-rad_sec </property> </product> </sum>
      </product> </function>
    </force>
    <!-- Vertical fin, 0.95 m aft, 0.08 m up: Y = -1/2 rho S CLa |u| (v - r l + p h).
         S = 0.012 m^2 = 0.12917 ft^2, CLa = 2.0 /rad, l = 3.1168 ft, h = 0.26247 ft. -->
    <force name="vfin-y" frame="BODY">
      <location unit="IN"> <x> 37.402 </x> <y> 0 </y> <z> 3.150 </z> </location>
      <direction> <x> 0 </x> <y> 1 </y> <z> 0 </z> </direction>
      <function> <product> <value> -0.12917 </value> <property> atmosphere/rho-slugs_ft3 </property>
        <abs> <property> velocities/u-aero-fps </property> </abs>
        <sum> <property> velocities/v-aero-fps </property>
          <product> <value> -3.1168 </value> <property> velocities/r-aero-rad_sec </property> </product>
          <product> <value> 0.26247 </value> <property> velocities/p-aero-rad_sec </property> </product> </sum>
      </product> </function>
    </force>
  </external_reactions>
</fdm_config>
