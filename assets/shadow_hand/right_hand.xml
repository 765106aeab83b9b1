<!--
  Right Shadow Dexterous Hand E3M5, written for gist-sim from Shadow's published dimensions and
  joint ranges (see README.md in this folder for the source of every number).

  Frames follow Shadow's convention: in the palm frame z runs from the wrist toward the finger tips,
  x points toward the thumb / first-finger side and -y is the palm (grasping) side. The root body
  rh_forearm has no joint; a scene places the hand by placing it (or attaching this model).
  Lengths in metres, angles in radians.
-->
<mujoco model="gist_sim right shadow hand E3M5">
  <compiler angle="radian" autolimits="true" inertiagrouprange="3 3"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <asset>
    <material name="rh_black" rgba="0.10 0.10 0.11 1" specular="0.3" shininess="0.4"/>
    <material name="rh_darkgrey" rgba="0.22 0.22 0.24 1" specular="0.3" shininess="0.3"/>
    <material name="rh_metal" rgba="0.72 0.73 0.75 1" specular="0.8" shininess="0.8" reflectance="0.1"/>
    <material name="rh_pad" rgba="0.55 0.55 0.56 1" specular="0.1" shininess="0.1"/>
    <material name="rh_blue" rgba="0.16 0.32 0.62 1" specular="0.4" shininess="0.5"/>
    <material name="rh_collision" rgba="0.3 0.6 0.9 0.4"/>
  </asset>

  <default>
    <default class="rh_hand">
      <joint type="hinge" damping="0.05" armature="0.0002"/>
      <position kp="1.0" forcerange="-1 1"/>
      <site group="4" type="sphere" size="0.003" rgba="1 0.2 0.2 1"/>

      <default class="rh_visual">
        <geom group="2" contype="0" conaffinity="0" density="0" material="rh_black"/>
        <default class="rh_vis_metal">
          <geom material="rh_metal"/>
        </default>
        <default class="rh_vis_grey">
          <geom material="rh_darkgrey"/>
        </default>
        <default class="rh_vis_pad">
          <geom material="rh_pad"/>
        </default>
        <!-- A joint axle along the local x axis (flexion joints): a short metal cylinder. -->
        <default class="rh_vis_axle">
          <geom type="cylinder" material="rh_metal" size="0.0072 0.0092" quat="0.7071068 0 0.7071068 0"/>
        </default>
      </default>

      <default class="rh_collision">
        <geom group="3" contype="1" conaffinity="1" condim="3" material="rh_collision"
              friction="1 0.005 0.0001" solref="0.004 1" solimp="0.95 0.99 0.001"/>
      </default>

      <!-- Finger joints: J4 abduction (about the palm normal), J3..J1 flexion (about x). -->
      <default class="rh_J4_toward_little">
        <joint axis="0 -1 0" range="-0.3491 0.3491"/>
      </default>
      <default class="rh_J4_toward_thumb">
        <joint axis="0 1 0" range="-0.3491 0.3491"/>
      </default>
      <default class="rh_J3">
        <joint axis="1 0 0" range="-0.2618 1.5708"/>
      </default>
      <default class="rh_J2">
        <joint axis="1 0 0" range="0 1.5708"/>
      </default>
      <!-- A light return spring on J1, preloaded against its 0 limit (0.03 N m), makes J2 flex first
           under the J0 tendon actuator; J1 follows once J2 is on its 90 deg stop. -->
      <default class="rh_J1">
        <joint axis="1 0 0" range="0 1.5708" stiffness="0.03" springref="-1.0"/>
      </default>
      <default class="rh_J0">
        <position kp="1.0" ctrlrange="0 3.1416" forcerange="-1 1"/>
      </default>
      <default class="rh_wrist">
        <joint damping="0.5"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="rh_forearm" childclass="rh_hand" quat="0 0.7071068 0 0.7071068">
      <inertial pos="0 0 0.09" mass="3.0" diaginertia="0.0138 0.0138 0.0074"/>
      <!-- Forearm: motor housing (dark) on a lighter base, a blue sleeve toward the wrist. -->
      <geom class="rh_vis_grey" type="cylinder" size="0.048 0.075" pos="0.003 0 0.085"/>
      <geom class="rh_vis_metal" type="cylinder" size="0.05 0.006" pos="0.003 0 0.006"/>
      <geom class="rh_visual" material="rh_blue" type="cylinder" size="0.049 0.012" pos="0.003 0 0.158"/>
      <geom class="rh_vis_grey" type="cylinder" size="0.032 0.018" pos="0.008 0 0.185"/>
      <geom class="rh_collision" type="cylinder" size="0.048 0.09" pos="0.003 0 0.09"/>

      <body name="rh_wrist" pos="0.01 0 0.213" quat="0.7071068 0 0 0.7071068">
        <joint name="rh_WRJ2" class="rh_wrist" axis="0 1 0" range="-0.5236 0.1745"/>
        <geom class="rh_vis_metal" type="cylinder" size="0.017 0.013" quat="0.7071068 0.7071068 0 0"/>
        <geom class="rh_vis_grey" type="box" size="0.016 0.0125 0.012" pos="0 0 0.018"/>
        <geom class="rh_vis_metal" type="cylinder" size="0.0125 0.024" pos="0 0 0.034"
              quat="0.7071068 0 0.7071068 0"/>
        <geom class="rh_collision" type="capsule" size="0.014 0.018" pos="0 0 0.03"
              quat="0.7071068 0 0.7071068 0" mass="0.1"/>

        <body name="rh_palm" pos="0 0 0.034">
          <joint name="rh_WRJ1" class="rh_wrist" axis="1 0 0" range="-0.6981 0.4887"/>
          <site name="rh_palm" pos="0 -0.011 0.05"/>
          <!-- Palm shell: black back, dark grey palm plate, metal knuckle bar. -->
          <geom class="rh_visual" type="box" size="0.0215 0.0105 0.042" pos="0.0095 0 0.046"/>
          <geom class="rh_visual" type="capsule" size="0.0105 0.033" pos="0.0315 0 0.05"/>
          <geom class="rh_vis_grey" type="box" size="0.026 0.001 0.034" pos="0.012 -0.0105 0.048"/>
          <geom class="rh_vis_grey" type="box" size="0.018 0.001 0.022" pos="0.008 0.0105 0.045"/>
          <geom class="rh_vis_metal" type="capsule" size="0.0075 0.033" pos="0.0 0.0 0.088"
                quat="0.7071068 0 0.7071068 0"/>
          <geom class="rh_vis_metal" type="box" size="0.02 0.012 0.006" pos="0 0 0.004"/>
          <geom class="rh_collision" type="box" size="0.032 0.011 0.044" pos="0.01 0 0.044" mass="0.3"/>

          <!-- First finger -->
          <body name="rh_ffknuckle" pos="0.033 0 0.095">
            <inertial pos="0 0 0" mass="0.008" diaginertia="3.2e-7 2.6e-7 2.6e-7"/>
            <joint name="rh_FFJ4" class="rh_J4_toward_little"/>
            <geom class="rh_vis_metal" type="box" size="0.0075 0.0082 0.006" pos="0 0 0.0"/>
            <body name="rh_ffproximal">
              <joint name="rh_FFJ3" class="rh_J3"/>
              <geom class="rh_vis_axle"/>
              <geom class="rh_visual" type="capsule" size="0.0095 0.0135" pos="0 0 0.0225"/>
              <geom class="rh_collision" type="capsule" size="0.009 0.0135" pos="0 0 0.0225" mass="0.03"/>
              <body name="rh_ffmiddle" pos="0 0 0.045">
                <joint name="rh_FFJ2" class="rh_J2"/>
                <geom class="rh_vis_axle"/>
                <geom class="rh_visual" type="capsule" size="0.0088 0.0055" pos="0 0 0.0125"/>
                <geom class="rh_collision" type="capsule" size="0.0085 0.0055" pos="0 0 0.0125" mass="0.017"/>
                <body name="rh_ffdistal" pos="0 0 0.025">
                  <joint name="rh_FFJ1" class="rh_J1"/>
                  <site name="rh_fftip" pos="0 0 0.026"/>
                  <geom class="rh_vis_axle" size="0.0065 0.0085"/>
                  <geom class="rh_visual" type="capsule" size="0.0082 0.0085" pos="0 0.001 0.0095"/>
                  <geom class="rh_vis_pad" type="ellipsoid" size="0.0072 0.0045 0.0105" pos="0 -0.0045 0.0155"/>
                  <geom class="rh_collision" type="capsule" size="0.0085 0.0045" pos="0 0 0.013" mass="0.012"/>
                </body>
              </body>
            </body>
          </body>

          <!-- Middle finger -->
          <body name="rh_mfknuckle" pos="0.011 0 0.099">
            <inertial pos="0 0 0" mass="0.008" diaginertia="3.2e-7 2.6e-7 2.6e-7"/>
            <joint name="rh_MFJ4" class="rh_J4_toward_little"/>
            <geom class="rh_vis_metal" type="box" size="0.0075 0.0082 0.006" pos="0 0 0.0"/>
            <body name="rh_mfproximal">
              <joint name="rh_MFJ3" class="rh_J3"/>
              <geom class="rh_vis_axle"/>
              <geom class="rh_visual" type="capsule" size="0.0095 0.0135" pos="0 0 0.0225"/>
              <geom class="rh_collision" type="capsule" size="0.009 0.0135" pos="0 0 0.0225" mass="0.03"/>
              <body name="rh_mfmiddle" pos="0 0 0.045">
                <joint name="rh_MFJ2" class="rh_J2"/>
                <geom class="rh_vis_axle"/>
                <geom class="rh_visual" type="capsule" size="0.0088 0.0055" pos="0 0 0.0125"/>
                <geom class="rh_collision" type="capsule" size="0.0085 0.0055" pos="0 0 0.0125" mass="0.017"/>
                <body name="rh_mfdistal" pos="0 0 0.025">
                  <joint name="rh_MFJ1" class="rh_J1"/>
                  <site name="rh_mftip" pos="0 0 0.026"/>
                  <geom class="rh_vis_axle" size="0.0065 0.0085"/>
                  <geom class="rh_visual" type="capsule" size="0.0082 0.0085" pos="0 0.001 0.0095"/>
                  <geom class="rh_vis_pad" type="ellipsoid" size="0.0072 0.0045 0.0105" pos="0 -0.0045 0.0155"/>
                  <geom class="rh_collision" type="capsule" size="0.0085 0.0045" pos="0 0 0.013" mass="0.012"/>
                </body>
              </body>
            </body>
          </body>

          <!-- Ring finger -->
          <body name="rh_rfknuckle" pos="-0.011 0 0.095">
            <inertial pos="0 0 0" mass="0.008" diaginertia="3.2e-7 2.6e-7 2.6e-7"/>
            <joint name="rh_RFJ4" class="rh_J4_toward_thumb"/>
            <geom class="rh_vis_metal" type="box" size="0.0075 0.0082 0.006" pos="0 0 0.0"/>
            <body name="rh_rfproximal">
              <joint name="rh_RFJ3" class="rh_J3"/>
              <geom class="rh_vis_axle"/>
              <geom class="rh_visual" type="capsule" size="0.0095 0.0135" pos="0 0 0.0225"/>
              <geom class="rh_collision" type="capsule" size="0.009 0.0135" pos="0 0 0.0225" mass="0.03"/>
              <body name="rh_rfmiddle" pos="0 0 0.045">
                <joint name="rh_RFJ2" class="rh_J2"/>
                <geom class="rh_vis_axle"/>
                <geom class="rh_visual" type="capsule" size="0.0088 0.0055" pos="0 0 0.0125"/>
                <geom class="rh_collision" type="capsule" size="0.0085 0.0055" pos="0 0 0.0125" mass="0.017"/>
                <body name="rh_rfdistal" pos="0 0 0.025">
                  <joint name="rh_RFJ1" class="rh_J1"/>
                  <site name="rh_rftip" pos="0 0 0.026"/>
                  <geom class="rh_vis_axle" size="0.0065 0.0085"/>
                  <geom class="rh_visual" type="capsule" size="0.0082 0.0085" pos="0 0.001 0.0095"/>
                  <geom class="rh_vis_pad" type="ellipsoid" size="0.0072 0.0045 0.0105" pos="0 -0.0045 0.0155"/>
                  <geom class="rh_collision" type="capsule" size="0.0085 0.0045" pos="0 0 0.013" mass="0.012"/>
                </body>
              </body>
            </body>
          </body>

          <!-- Little finger, on its own metacarpal (LFJ5 cups it toward the palm). -->
          <body name="rh_lfmetacarpal" pos="-0.033 0 0.02071">
            <joint name="rh_LFJ5" axis="0.5736 0 0.8192" range="0 0.7854"/>
            <geom class="rh_visual" type="box" size="0.0045 0.0105 0.032" pos="0.0043 0 0.033"/>
            <geom class="rh_visual" type="capsule" size="0.0105 0.026" pos="-0.0001 0 0.037"/>
            <geom class="rh_vis_grey" type="box" size="0.0062 0.001 0.026" pos="0.0015 -0.0105 0.036"/>
            <geom class="rh_collision" type="box" size="0.0088 0.0105 0.032" pos="0 0 0.033" mass="0.03"/>
            <body name="rh_lfknuckle" pos="0 0 0.06579">
              <inertial pos="0 0 0" mass="0.008" diaginertia="3.2e-7 2.6e-7 2.6e-7"/>
              <joint name="rh_LFJ4" class="rh_J4_toward_thumb"/>
              <geom class="rh_vis_metal" type="box" size="0.0075 0.0082 0.006" pos="0 0 0.0"/>
              <body name="rh_lfproximal">
                <joint name="rh_LFJ3" class="rh_J3"/>
                <geom class="rh_vis_axle"/>
                <geom class="rh_visual" type="capsule" size="0.0095 0.0135" pos="0 0 0.0225"/>
                <geom class="rh_collision" type="capsule" size="0.009 0.0135" pos="0 0 0.0225" mass="0.03"/>
                <body name="rh_lfmiddle" pos="0 0 0.045">
                  <joint name="rh_LFJ2" class="rh_J2"/>
                  <geom class="rh_vis_axle"/>
                  <geom class="rh_visual" type="capsule" size="0.0088 0.0055" pos="0 0 0.0125"/>
                  <geom class="rh_collision" type="capsule" size="0.0085 0.0055" pos="0 0 0.0125" mass="0.017"/>
                  <body name="rh_lfdistal" pos="0 0 0.025">
                    <joint name="rh_LFJ1" class="rh_J1"/>
                    <site name="rh_lftip" pos="0 0 0.026"/>
                    <geom class="rh_vis_axle" size="0.0065 0.0085"/>
                    <geom class="rh_visual" type="capsule" size="0.0082 0.0085" pos="0 0.001 0.0095"/>
                    <geom class="rh_vis_pad" type="ellipsoid" size="0.0072 0.0045 0.0105" pos="0 -0.0045 0.0155"/>
                    <geom class="rh_collision" type="capsule" size="0.0085 0.0045" pos="0 0 0.013" mass="0.012"/>
                  </body>
                </body>
              </body>
            </body>
          </body>

          <!-- Thumb: base 34 mm toward the thumb side, 29 mm up, 8.5 mm toward the palm, tilted 45 deg. -->
          <body name="rh_thbase" pos="0.034 -0.0085 0.029" quat="0.9238795 0 0.3826834 0">
            <inertial pos="0 0 0" mass="0.01" diaginertia="1.6e-7 1.6e-7 1.6e-7"/>
            <joint name="rh_THJ5" axis="0 0 -1" range="-1.0472 1.0472"/>
            <geom class="rh_vis_metal" type="cylinder" size="0.012 0.006" pos="0 0 0.002"/>
            <body name="rh_thproximal">
              <joint name="rh_THJ4" axis="1 0 0" range="0 1.2217"/>
              <geom class="rh_vis_axle" size="0.009 0.011"/>
              <geom class="rh_visual" type="capsule" size="0.0105 0.012" pos="0 0 0.02"/>
              <geom class="rh_vis_grey" type="box" size="0.0015 0.0075 0.011" pos="-0.0102 0 0.02"/>
              <geom class="rh_collision" type="capsule" size="0.0105 0.012" pos="0 0 0.02" mass="0.04"/>
              <body name="rh_thhub" pos="0 0 0.038">
                <inertial pos="0 0 0" mass="0.005" diaginertia="1e-6 1e-6 3e-7"/>
                <joint name="rh_THJ3" axis="1 0 0" range="-0.2094 0.2094"/>
                <geom class="rh_vis_axle" size="0.0085 0.01"/>
                <body name="rh_thmiddle">
                  <joint name="rh_THJ2" axis="0 -1 0" range="-0.6981 0.6981"/>
                  <geom class="rh_vis_metal" type="cylinder" size="0.0085 0.01" quat="0.7071068 0.7071068 0 0"/>
                  <geom class="rh_visual" type="capsule" size="0.0095 0.008" pos="0 0 0.016"/>
                  <geom class="rh_vis_grey" type="box" size="0.0015 0.0068 0.008" pos="-0.0092 0 0.016"/>
                  <geom class="rh_collision" type="capsule" size="0.0095 0.008" pos="0 0 0.016" mass="0.02"/>
                  <body name="rh_thdistal" pos="0 0 0.032" quat="0.7071068 0 0 -0.7071068">
                    <joint name="rh_THJ1" axis="1 0 0" range="-0.2618 1.5708"/>
                    <site name="rh_thtip" pos="0 0 0.0275"/>
                    <geom class="rh_vis_axle" size="0.0075 0.0095"/>
                    <geom class="rh_visual" type="capsule" size="0.009 0.009" pos="0 0.001 0.0105"/>
                    <geom class="rh_vis_pad" type="ellipsoid" size="0.0078 0.0048 0.011" pos="0 -0.0045 0.0165"/>
                    <geom class="rh_collision" type="capsule" size="0.0095 0.0045" pos="0 0 0.0135" mass="0.017"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- Links that touch through a joint carrier (knuckle, hub, base) or overlap at rest. -->
    <exclude body1="rh_forearm" body2="rh_palm"/>
    <exclude body1="rh_palm" body2="rh_ffproximal"/>
    <exclude body1="rh_palm" body2="rh_mfproximal"/>
    <exclude body1="rh_palm" body2="rh_rfproximal"/>
    <exclude body1="rh_palm" body2="rh_lfproximal"/>
    <exclude body1="rh_lfmetacarpal" body2="rh_lfproximal"/>
    <exclude body1="rh_palm" body2="rh_thproximal"/>
    <exclude body1="rh_thproximal" body2="rh_thmiddle"/>
  </contact>

  <tendon>
    <!-- J0 = J1 + J2: the one actuated distal pair of each finger. -->
    <fixed name="rh_FFJ0" group="4"><joint joint="rh_FFJ2" coef="1"/><joint joint="rh_FFJ1" coef="1"/></fixed>
    <fixed name="rh_MFJ0" group="4"><joint joint="rh_MFJ2" coef="1"/><joint joint="rh_MFJ1" coef="1"/></fixed>
    <fixed name="rh_RFJ0" group="4"><joint joint="rh_RFJ2" coef="1"/><joint joint="rh_RFJ1" coef="1"/></fixed>
    <fixed name="rh_LFJ0" group="4"><joint joint="rh_LFJ2" coef="1"/><joint joint="rh_LFJ1" coef="1"/></fixed>
    <!-- J2 - J1 >= 0: the loop-back keeps the distal joint from leading the middle one. -->
    <fixed name="rh_FFJ1_lag" group="4" range="0 1.5708" solreflimit="0.005 1"><joint joint="rh_FFJ2" coef="1"/><joint joint="rh_FFJ1" coef="-1"/></fixed>
    <fixed name="rh_MFJ1_lag" group="4" range="0 1.5708" solreflimit="0.005 1"><joint joint="rh_MFJ2" coef="1"/><joint joint="rh_MFJ1" coef="-1"/></fixed>
    <fixed name="rh_RFJ1_lag" group="4" range="0 1.5708" solreflimit="0.005 1"><joint joint="rh_RFJ2" coef="1"/><joint joint="rh_RFJ1" coef="-1"/></fixed>
    <fixed name="rh_LFJ1_lag" group="4" range="0 1.5708" solreflimit="0.005 1"><joint joint="rh_LFJ2" coef="1"/><joint joint="rh_LFJ1" coef="-1"/></fixed>
  </tendon>

  <actuator>
    <position name="rh_A_WRJ2" class="rh_hand" joint="rh_WRJ2" ctrlrange="-0.5236 0.1745" kp="30" forcerange="-10 10"/>
    <position name="rh_A_WRJ1" class="rh_hand" joint="rh_WRJ1" ctrlrange="-0.6981 0.4887" kp="30" forcerange="-10 10"/>
    <position name="rh_A_THJ5" class="rh_hand" joint="rh_THJ5" ctrlrange="-1.0472 1.0472" kp="1.0" forcerange="-2 2"/>
    <position name="rh_A_THJ4" class="rh_hand" joint="rh_THJ4" ctrlrange="0 1.2217" kp="1.5" forcerange="-2 2"/>
    <position name="rh_A_THJ3" class="rh_hand" joint="rh_THJ3" ctrlrange="-0.2094 0.2094"/>
    <position name="rh_A_THJ2" class="rh_hand" joint="rh_THJ2" ctrlrange="-0.6981 0.6981" kp="1.5"/>
    <position name="rh_A_THJ1" class="rh_hand" joint="rh_THJ1" ctrlrange="-0.2618 1.5708"/>
    <position name="rh_A_FFJ4" class="rh_hand" joint="rh_FFJ4" ctrlrange="-0.3491 0.3491"/>
    <position name="rh_A_FFJ3" class="rh_hand" joint="rh_FFJ3" ctrlrange="-0.2618 1.5708"/>
    <position name="rh_A_FFJ0" class="rh_J0" tendon="rh_FFJ0"/>
    <position name="rh_A_MFJ4" class="rh_hand" joint="rh_MFJ4" ctrlrange="-0.3491 0.3491"/>
    <position name="rh_A_MFJ3" class="rh_hand" joint="rh_MFJ3" ctrlrange="-0.2618 1.5708"/>
    <position name="rh_A_MFJ0" class="rh_J0" tendon="rh_MFJ0"/>
    <position name="rh_A_RFJ4" class="rh_hand" joint="rh_RFJ4" ctrlrange="-0.3491 0.3491"/>
    <position name="rh_A_RFJ3" class="rh_hand" joint="rh_RFJ3" ctrlrange="-0.2618 1.5708"/>
    <position name="rh_A_RFJ0" class="rh_J0" tendon="rh_RFJ0"/>
    <position name="rh_A_LFJ5" class="rh_hand" joint="rh_LFJ5" ctrlrange="0 0.7854"/>
    <position name="rh_A_LFJ4" class="rh_hand" joint="rh_LFJ4" ctrlrange="-0.3491 0.3491"/>
    <position name="rh_A_LFJ3" class="rh_hand" joint="rh_LFJ3" ctrlrange="-0.2618 1.5708"/>
    <position name="rh_A_LFJ0" class="rh_J0" tendon="rh_LFJ0"/>
  </actuator>
</mujoco>
