<?xml version="1.0"?>
<!--
  cuesim B757: a Boeing 757-200-class twin-jet transport for motion-cueing research.
  Written for cuesim (not a copy of any JSBSim file). Geometry, mass and engines from public
  757-200 data; aerodynamic coefficients derived from JSBSim's bundled 737 model (a similar
  twin-jet transport) by the rules in SOURCES.md, which also lists every source and checks
  the result against public 757-200 figures. No <input> or <output> elements: the model opens
  no network ports and writes no files.
  Frames: JSBSim structural frame, inches, x aft from the nose, y right, z up.
-->
<fdm_config name="B757" release="ALPHA" version="2.0">

  <fileheader>
    <author> cuesim developers </author>
    <filecreationdate> 2026-12-13 </filecreationdate>
    <version> 0.1.0 </version>
    <description> Boeing 757-200 class (cuesim research model; not endorsed by the manufacturer) </description>
    <reference refID="SOURCES.md" author="cuesim" title="B757 sources and derivation" date="2026"/>
  </fileheader>

  <metrics>
    <!-- 185.25 m2, 38.05 m span; MAC = 0.995 S/b as for the 737 planform -->
    <wingarea  unit="FT2"> 1994.0 </wingarea>
    <wingspan  unit="FT">   124.83 </wingspan>
    <chord     unit="FT">    15.90 </chord>
    <!-- tail areas 50.35 m2 / 34.37 m2; arms scaled with the fuselage length (47.32 m / 33.40 m) -->
    <htailarea unit="FT2">  542.0 </htailarea>
    <htailarm  unit="FT">    68.1 </htailarm>
    <vtailarea unit="FT2">  370.0 </vtailarea>
    <vtailarm  unit="FT">    63.1 </vtailarm>
    <location name="AERORP" unit="IN"> <x> 1000 </x> <y> 0 </y> <z> 30 </z> </location>
    <!-- captain's eye: 2.9 m aft of the nose, 0.53 m left, 3.6 m above the CG -->
    <location name="EYEPOINT" unit="IN"> <x> 115 </x> <y> -21 </y> <z> 85 </z> </location>
    <location name="VRP" unit="IN"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </metrics>

  <mass_balance negated_crossproduct_inertia="true">
    <!-- 737 inertias x (mass ratio) x (length ratio)^2, see SOURCES.md -->
    <ixx unit="SLUG*FT2"> 1.50e6 </ixx>
    <iyy unit="SLUG*FT2"> 4.54e6 </iyy>
    <izz unit="SLUG*FT2"> 5.45e6 </izz>
    <ixy unit="SLUG*FT2"> 0 </ixy>
    <ixz unit="SLUG*FT2"> 2.3e4 </ixz>
    <iyz unit="SLUG*FT2"> 0 </iyz>
    <!-- operating empty weight 57,840 kg -->
    <emptywt unit="LBS"> 127500 </emptywt>
    <location name="CG" unit="IN"> <x> 1000 </x> <y> 0 </y> <z> -55 </z> </location>
    <pointmass name="payload">
      <!-- 13,600 kg of passengers and cargo (max. payload about 25,000 kg) -->
      <weight unit="LBS"> 30000 </weight>
      <location unit="IN"> <x> 1000 </x> <y> 0 </y> <z> -40 </z> </location>
    </pointmass>
  </mass_balance>

  <ground_reactions>
    <!-- wheelbase 22.2 m, main track 7.32 m; springs scaled with the weight from the 737 -->
    <contact name="Nose Gear" type="BOGEY">
      <location unit="IN"> <x> 142 </x> <y> 0 </y> <z> -125 </z> </location>
      <static_friction> 0.80 </static_friction>
      <dynamic_friction> 0.50 </dynamic_friction>
      <rolling_friction> 0.02 </rolling_friction>
      <spring_coeff unit="LBS/FT"> 225000 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 10000 </damping_coeff>
      <damping_coeff_rebound unit="LBS/FT/SEC"> 20000 </damping_coeff_rebound>
      <max_steer unit="DEG"> 65 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 1 </retractable>
    </contact>
    <contact name="Left Main Gear" type="BOGEY">
      <location unit="IN"> <x> 1016 </x> <y> -144 </y> <z> -125 </z> </location>
      <static_friction> 0.80 </static_friction>
      <dynamic_friction> 0.50 </dynamic_friction>
      <rolling_friction> 0.02 </rolling_friction>
      <spring_coeff unit="LBS/FT"> 300000 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 25000 </damping_coeff>
      <damping_coeff_rebound unit="LBS/FT/SEC"> 50000 </damping_coeff_rebound>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> LEFT </brake_group>
      <retractable> 1 </retractable>
    </contact>
    <contact name="Right Main Gear" type="BOGEY">
      <location unit="IN"> <x> 1016 </x> <y> 144 </y> <z> -125 </z> </location>
      <static_friction> 0.80 </static_friction>
      <dynamic_friction> 0.50 </dynamic_friction>
      <rolling_friction> 0.02 </rolling_friction>
      <spring_coeff unit="LBS/FT"> 300000 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 25000 </damping_coeff>
      <damping_coeff_rebound unit="LBS/FT/SEC"> 50000 </damping_coeff_rebound>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> RIGHT </brake_group>
      <retractable> 1 </retractable>
    </contact>
    <contact name="Tail" type="STRUCTURE">
      <location unit="IN"> <x> 1650 </x> <y> 0 </y> <z> -20 </z> </location>
      <static_friction> 0.20 </static_friction>
      <dynamic_friction> 0.20 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 300000 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 50000 </damping_coeff>
    </contact>
  </ground_reactions>

  <propulsion>
    <!-- two RB211-535E4 class engines, 40,100 lbf (178 kN) each, on the wing at 34 % semi-span -->
    <engine file="RB211-535">
      <feed> 0 </feed> <feed> 1 </feed> <feed> 2 </feed>
      <thruster file="direct">
        <location unit="IN"> <x> 890 </x> <y> -255 </y> <z> -55 </z> </location>
        <orient unit="DEG"> <roll> 0 </roll> <pitch> 0 </pitch> <yaw> 0 </yaw> </orient>
      </thruster>
    </engine>
    <engine file="RB211-535">
      <feed> 0 </feed> <feed> 1 </feed> <feed> 2 </feed>
      <thruster file="direct">
        <location unit="IN"> <x> 890 </x> <y> 255 </y> <z> -55 </z> </location>
        <orient unit="DEG"> <roll> 0 </roll> <pitch> 0 </pitch> <yaw> 0 </yaw> </orient>
      </thruster>
    </engine>
    <!-- usable fuel about 34,700 kg (76,500 lb); 13,600 kg loaded by default -->
    <tank type="FUEL">
      <location unit="IN"> <x> 990 </x> <y> -200 </y> <z> -40 </z> </location>
      <capacity unit="LBS"> 24700 </capacity>
      <contents unit="LBS"> 15000 </contents>
    </tank>
    <tank type="FUEL">
      <location unit="IN"> <x> 990 </x> <y> 200 </y> <z> -40 </z> </location>
      <capacity unit="LBS"> 24700 </capacity>
      <contents unit="LBS"> 15000 </contents>
    </tank>
    <tank type="FUEL">
      <location unit="IN"> <x> 960 </x> <y> 0 </y> <z> -50 </z> </location>
      <capacity unit="LBS"> 27100 </capacity>
      <contents unit="LBS"> 0 </contents>
    </tank>
  </propulsion>

  <flight_control name="cuesim B757 FCS">
    <channel name="Pitch">
      <summer name="fcs/pitch-sum">
        <input> fcs/elevator-cmd-norm </input>
        <input> fcs/pitch-trim-cmd-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/elevator-surface">
        <input> fcs/pitch-sum </input>
        <range> <min> -0.3 </min> <max> 0.3 </max> </range>
        <output> fcs/elevator-pos-rad </output>
      </aerosurface_scale>
      <pure_gain name="fcs/elevator-pos-norm">
        <input> fcs/elevator-pos-rad </input>
        <gain> 3.3333333 </gain>
      </pure_gain>
    </channel>
    <channel name="Roll">
      <summer name="fcs/roll-sum">
        <input> fcs/aileron-cmd-norm </input>
        <input> fcs/roll-trim-cmd-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/left-aileron-surface">
        <input> fcs/roll-sum </input>
        <range> <min> -0.35 </min> <max> 0.35 </max> </range>
        <output> fcs/left-aileron-pos-rad </output>
      </aerosurface_scale>
      <pure_gain name="fcs/right-aileron-surface">
        <input> fcs/left-aileron-pos-rad </input>
        <gain> -1 </gain>
        <output> fcs/right-aileron-pos-rad </output>
      </pure_gain>
    </channel>
    <channel name="Yaw">
      <summer name="fcs/yaw-sum">
        <input> fcs/rudder-cmd-norm </input>
        <input> fcs/yaw-trim-cmd-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <!-- yaw damper: 1 unit of normalised rudder per rad/s of yaw rate, airborne above Mach 0.11 -->
      <scheduled_gain name="fcs/yaw-damper">
        <input> velocities/r-aero-rad_sec </input>
        <table>
          <independentVar> velocities/mach </independentVar>
          <tableData>
            0.10 0.0
            0.11 1.0
          </tableData>
        </table>
      </scheduled_gain>
      <summer name="fcs/rudder-sum">
        <input> fcs/yaw-sum </input>
        <input> fcs/yaw-damper </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/rudder-surface">
        <input> fcs/rudder-sum </input>
        <range> <min> -0.35 </min> <max> 0.35 </max> </range>
        <output> fcs/rudder-pos-rad </output>
      </aerosurface_scale>
    </channel>
    <channel name="Flaps">
      <!-- 757 detents 0, 1, 5, 15, 20, 25, 30 deg as fractions of 30 deg -->
      <kinematic name="fcs/flap-control">
        <input> fcs/flap-cmd-norm </input>
        <traverse>
          <setting> <position> 0.0 </position> <time> 0 </time> </setting>
          <setting> <position> 0.0333 </position> <time> 3 </time> </setting>
          <setting> <position> 0.1667 </position> <time> 4 </time> </setting>
          <setting> <position> 0.5 </position> <time> 6 </time> </setting>
          <setting> <position> 0.6667 </position> <time> 3 </time> </setting>
          <setting> <position> 0.8333 </position> <time> 3 </time> </setting>
          <setting> <position> 1.0 </position> <time> 3 </time> </setting>
        </traverse>
        <output> fcs/flap-pos-norm </output>
      </kinematic>
    </channel>
    <channel name="Gear">
      <kinematic name="gear/gear-control">
        <input> gear/gear-cmd-norm </input>
        <traverse>
          <setting> <position> 0 </position> <time> 0 </time> </setting>
          <setting> <position> 1 </position> <time> 7 </time> </setting>
        </traverse>
        <output> gear/gear-pos-norm </output>
      </kinematic>
    </channel>
    <channel name="Speedbrake">
      <kinematic name="fcs/speedbrake-control">
        <input> fcs/speedbrake-cmd-norm </input>
        <traverse>
          <setting> <position> 0 </position> <time> 0 </time> </setting>
          <setting> <position> 1 </position> <time> 1 </time> </setting>
        </traverse>
        <output> fcs/speedbrake-pos-norm </output>
      </kinematic>
    </channel>
  </flight_control>

  <aerodynamics>
    <!-- ground effect against height above ground / span (coarser tables than the 737's) -->
    <function name="aero/function/kCLge">
      <table>
        <independentVar> aero/h_b-mac-ft </independentVar>
        <tableData>
          0.00 1.20
          0.10 1.13
          0.20 1.07
          0.40 1.03
          0.70 1.01
          1.10 1.00
        </tableData>
      </table>
    </function>
    <function name="aero/function/kCDge">
      <table>
        <independentVar> aero/h_b-mac-ft </independentVar>
        <tableData>
          0.00 0.05
          0.10 0.52
          0.20 0.71
          0.40 0.88
          0.60 0.96
          0.80 1.00
        </tableData>
      </table>
    </function>
    <function name="aero/function/kCLsb">
      <description> lift loss with the speedbrake (flight spoilers) out: 15 % at full </description>
      <table>
        <independentVar> fcs/speedbrake-pos-norm </independentVar>
        <tableData>
          0.0 1.00
          1.0 0.85
        </tableData>
      </table>
    </function>

    <!-- One function per axis: the coefficients of each axis summed inside one product with its
         dynamic pressure and reference area (and span or chord), the same terms as separate
         functions would give, but JSBSim reads q S once per axis instead of once per term
         (10 % of its step; benchmarks/vehicle_step.py). -->
    <axis name="DRAG">
      <function name="aero/coefficient/CD">
        <description> drag: CD0(alpha) + CDi + CDmach + CDflap + CDgear + CDsb + CDbeta + CDde </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <sum>
            <!-- CD0: zero-lift drag (757 clean CD0 0.020, the 737's 0.021 scaled by wetted area / S) -->
            <table>
              <independentVar> aero/alpha-rad </independentVar>
              <tableData>
                -1.57 1.500
                -0.26 0.040
                 0.00 0.020
                 0.26 0.040
                 1.57 1.500
              </tableData>
            </table>
            <!-- CDi: induced drag K CL^2, K = 0.043 (737) x AR_737 / AR_757 = 0.042, with ground effect -->
            <product>
              <property> aero/cl-squared </property>
              <property> aero/function/kCDge </property>
              <value> 0.042 </value>
            </product>
            <!-- CDmach: wave drag, drag-divergence Mach 0.80 (757 cruise Mach) -->
            <table>
              <independentVar> velocities/mach </independentVar>
              <tableData>
                0.00 0.000
                0.80 0.000
                1.10 0.023
                1.80 0.015
              </tableData>
            </table>
            <!-- CDflap: flap drag, 0.065 at 30 deg (larger flaps than the 737's 0.059) -->
            <product> <property> fcs/flap-pos-norm </property> <value> 0.065 </value> </product>
            <!-- CDgear -->
            <product> <property> gear/gear-pos-norm </property> <value> 0.015 </value> </product>
            <!-- CDsb: speedbrake -->
            <product> <property> fcs/speedbrake-pos-norm </property> <value> 0.025 </value> </product>
            <!-- CDbeta: sideslip -->
            <table>
              <independentVar> aero/beta-rad </independentVar>
              <tableData>
                -1.57 1.23
                -0.26 0.05
                 0.00 0.00
                 0.26 0.05
                 1.57 1.23
              </tableData>
            </table>
            <!-- CDde: elevator deflection -->
            <product>
              <abs> <property> fcs/elevator-pos-rad </property> </abs>
              <value> 0.059 </value>
            </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="SIDE">
      <function name="aero/coefficient/CY">
        <description> side force: CYb beta </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> aero/beta-rad </property>
          <value> -1.0 </value>
        </product>
      </function>
    </axis>

    <axis name="LIFT">
      <function name="aero/coefficient/CL">
        <description> lift: (CL(alpha) + dCLflap) kCLge kCLsb + CLde </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <sum>
            <product>
              <property> aero/function/kCLge </property>
              <property> aero/function/kCLsb </property>
              <sum>
                <!-- CLalpha: lift curve, slope 4.6 /rad (737: 4.35), CLmax clean 1.40 at 14.9 deg
                     (737: 1.20 at 13.2 deg) -->
                <table>
                  <independentVar> aero/alpha-rad </independentVar>
                  <tableData>
                    -0.20 -0.72
                     0.00  0.20
                     0.26  1.40
                     0.46  0.30
                  </tableData>
                </table>
                <!-- dCLflap: flap lift 1.0 at 30 deg (737: 0.9), for 1.3 Vs(flaps 30) = 135-144 kt
                     at 80-90 t -->
                <product> <property> fcs/flap-pos-norm </property> <value> 1.0 </value> </product>
              </sum>
            </product>
            <!-- CLde: elevator -->
            <product> <property> fcs/elevator-pos-rad </property> <value> 0.2 </value> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="ROLL">
      <function name="aero/coefficient/Cl">
        <description> rolling moment: Clb beta + (Clp p + Clr r) b/2V + Clda(M) da + Cldr dr </description>
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <sum>
            <product> <property> aero/beta-rad </property> <value> -0.09 </value> </product>
            <product>
              <property> aero/bi2vel </property>
              <sum>
                <product> <property> velocities/p-aero-rad_sec </property> <value> -0.4 </value> </product>
                <product> <property> velocities/r-aero-rad_sec </property> <value> 0.09 </value> </product>
              </sum>
            </product>
            <product>
              <property> fcs/left-aileron-pos-rad </property>
              <table>
                <independentVar> velocities/mach </independentVar>
                <tableData>
                  0.0 0.100
                  2.0 0.033
                </tableData>
              </table>
            </product>
            <product> <property> fcs/rudder-pos-rad </property> <value> 0.01 </value> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="PITCH">
      <function name="aero/coefficient/Cm">
        <description> pitching moment: Cmalpha alpha + Cmde(M) de + (Cmq q + Cmadot alphadot) c/2V </description>
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> metrics/cbarw-ft </property>
          <sum>
            <product> <property> aero/alpha-rad </property> <value> -0.6 </value> </product>
            <product>
              <property> fcs/elevator-pos-rad </property>
              <table>
                <independentVar> velocities/mach </independentVar>
                <tableData>
                  0.0 -1.20
                  2.0 -0.30
                </tableData>
              </table>
            </product>
            <product>
              <property> aero/ci2vel </property>
              <sum>
                <product> <property> velocities/q-aero-rad_sec </property> <value> -27.0 </value> </product>
                <product> <property> aero/alphadot-rad_sec </property> <value> -16.0 </value> </product>
              </sum>
            </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="YAW">
      <function name="aero/coefficient/Cn">
        <description> yawing moment: Cnb beta + Cnr r b/2V + Cndr dr </description>
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <sum>
            <product> <property> aero/beta-rad </property> <value> 0.26 </value> </product>
            <product>
              <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property>
              <value> -0.35 </value>
            </product>
            <product> <property> fcs/rudder-pos-rad </property> <value> -0.20 </value> </product>
          </sum>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
