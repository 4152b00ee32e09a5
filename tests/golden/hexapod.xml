<mujoco model="hexapod">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true" />
  <option timestep="0.001" gravity="0.0 0.0 -9.81" integrator="implicitfast" solver="Newton" />
  <default>
    <geom contype="0" conaffinity="0" group="1" rgba="0.7 0.7 0.75 1" />
    <joint solreffriction="0.002 1.0" />
    <equality solref="0.002 1.0" solimp="0.999 0.9999 0.001" />
  </default>
  <worldbody>
    <light pos="0.0 0.0 2.732823" dir="0 0 -1" />
    <geom name="base" type="cylinder" size="0.6489719999999999 0.01094115" pos="0.0 0.0 -0.0218823" rgba="0.3 0.3 0.35 1" />
    <body name="crank1" pos="-0.19509929185668562 -0.5043924289846347 0.0">
      <joint name="crank1" type="hinge" axis="-0.8760164387207692 -0.4822812448053323 0.0" ref="-0.24650478292750713" armature="0.0" damping="0.0" frictionloss="0.0" />
      <inertial pos="0.07015537155036632 -0.12743033117012634 -0.036602384355421104" mass="0.18" diaginertia="0.00315 0.00315 0.00315" />
      <geom type="capsule" fromto="0.0 0.0 0.0 0.17057343187517565 -0.3098298595293395 -0.08899381724229237" size="0.0218823" />
      <body name="rod1" pos="0.17057343187517565 -0.3098298595293395 -0.08899381724229237" zaxis="-0.16630171021121076 0.47368479163301846 0.8648505416292519">
        <joint name="tip1" type="ball" />
        <inertial pos="0.0 0.0 0.4554705" mass="0.1" diaginertia="0.006915112545675 0.006915112545675 6.915112545675e-06" />
        <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.0 0.910941" size="0.01094115" rgba="0.8 0.5 0.2 1" />
      </body>
    </body>
    <body name="crank2" pos="0.19509929185668567 -0.5043924289846347 0.0">
      <joint name="crank2" type="hinge" axis="-0.8760164387207692 0.48228124480533235 0.0" ref="-0.24650478292750713" armature="0.0" damping="0.0" frictionloss="0.0" />
      <inertial pos="-0.07015537155036633 -0.12743033117012634 -0.036602384355421104" mass="0.18" diaginertia="0.00315 0.00315 0.00315" />
      <geom type="capsule" fromto="0.0 0.0 0.0 -0.17057343187517568 -0.3098298595293395 -0.08899381724229237" size="0.0218823" />
      <body name="rod2" pos="-0.17057343187517568 -0.3098298595293395 -0.08899381724229237" zaxis="0.16630171021121076 0.47368479163301846 0.8648505416292519">
        <joint name="tip2" type="ball" />
        <inertial pos="0.0 0.0 0.4554705" mass="0.1" diaginertia="0.006915112545675 0.006915112545675 6.915112545675e-06" />
        <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.0 0.910941" size="0.01094115" rgba="0.8 0.5 0.2 1" />
      </body>
    </body>
    <body name="crank3" pos="0.5343663029055749 0.08323527148407296 0.0">
      <joint name="crank3" type="hinge" axis="0.855676029130584 -0.5175118676622942 0.0" ref="-0.2465047829275071" armature="0.0" damping="0.0" frictionloss="0.0" />
      <inertial pos="0.07528021823081026 0.12447149955961646 -0.036602384355421104" mass="0.18" diaginertia="0.00315 0.00315 0.00315" />
      <geom type="capsule" fromto="0.0 0.0 0.0 0.18303381326578438 0.30263585497926615 -0.08899381724229237" size="0.0218823" />
      <body name="rod3" pos="0.18303381326578438 0.30263585497926615 -0.08899381724229237" zaxis="-0.32707220783492713 -0.3808639015522157 0.8648505416292519">
        <joint name="tip3" type="ball" />
        <inertial pos="0.0 0.0 0.4554705" mass="0.1" diaginertia="0.006915112545675 0.006915112545675 6.915112545675e-06" />
        <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.0 0.910941" size="0.01094115" rgba="0.8 0.5 0.2 1" />
      </body>
    </body>
    <body name="crank4" pos="0.33926701104888923 0.42115715750056154 0.0">
      <joint name="crank4" type="hinge" axis="0.020340409590184884 -0.9997931124676263 0.0" ref="-0.2465047829275071" armature="0.0" damping="0.0" frictionloss="0.0" />
      <inertial pos="0.14543558978117654 0.0029588316105098487 -0.036602384355421104" mass="0.18" diaginertia="0.00315 0.00315 0.00315" />
      <geom type="capsule" fromto="0.0 0.0 0.0 0.35360724514096 0.007194004550073296 -0.08899381724229237" size="0.0218823" />
      <body name="rod4" pos="0.35360724514096 0.007194004550073296 -0.08899381724229237" zaxis="-0.49337391804613795 -0.0928208900808027 0.8648505416292519">
        <joint name="tip4" type="ball" />
        <inertial pos="0.0 0.0 0.4554705" mass="0.1" diaginertia="0.006915112545675 0.006915112545675 6.915112545675e-06" />
        <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.0 0.910941" size="0.01094115" rgba="0.8 0.5 0.2 1" />
      </body>
    </body>
    <body name="crank5" pos="-0.3392670110488889 0.42115715750056176 0.0">
      <joint name="crank5" type="hinge" axis="0.02034040959018567 0.9997931124676263 0.0" ref="-0.24650478292750724" armature="0.0" damping="0.0" frictionloss="0.0" />
      <inertial pos="-0.14543558978117654 0.0029588316105099628 -0.036602384355421125" mass="0.18" diaginertia="0.00315 0.00315 0.00315" />
      <geom type="capsule" fromto="0.0 0.0 0.0 -0.35360724514096 0.007194004550073574 -0.08899381724229241" size="0.0218823" />
      <body name="rod5" pos="-0.35360724514096 0.007194004550073574 -0.08899381724229241" zaxis="0.4933739180461377 -0.09282089008080312 0.8648505416292519">
        <joint name="tip5" type="ball" />
        <inertial pos="0.0 0.0 0.4554705" mass="0.1" diaginertia="0.006915112545675 0.006915112545675 6.915112545675e-06" />
        <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.0 0.910941" size="0.01094115" rgba="0.8 0.5 0.2 1" />
      </body>
    </body>
    <body name="crank6" pos="-0.5343663029055747 0.08323527148407317 0.0">
      <joint name="crank6" type="hinge" axis="0.8556760291305843 0.5175118676622938 0.0" ref="-0.24650478292750727" armature="0.0" damping="0.0" frictionloss="0.0" />
      <inertial pos="-0.07528021823081021 0.12447149955961648 -0.03660238435542113" mass="0.18" diaginertia="0.00315 0.00315 0.00315" />
      <geom type="capsule" fromto="0.0 0.0 0.0 -0.18303381326578427 0.3026358549792662 -0.08899381724229243" size="0.0218823" />
      <body name="rod6" pos="-0.18303381326578427 0.3026358549792662 -0.08899381724229243" zaxis="0.32707220783492696 -0.3808639015522156 0.8648505416292519">
        <joint name="tip6" type="ball" />
        <inertial pos="0.0 0.0 0.4554705" mass="0.1" diaginertia="0.006915112545675 0.006915112545675 6.915112545675e-06" />
        <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.0 0.910941" size="0.01094115" rgba="0.8 0.5 0.2 1" />
      </body>
    </body>
    <body name="plate" pos="0.0 0.0 0.698834">
      <freejoint name="plate" />
      <inertial pos="0.0 0.0 0.0" mass="2.2639" diaginertia="0.1146 0.1146 0.2292" />
      <geom type="cylinder" size="0.42125900000000005 0.01094115" rgba="0.2 0.5 0.8 0.8" />
      <geom name="platform_joint1" type="sphere" pos="-0.17601690618302052 -0.3827233907390007 0.0" size="0.0218823" />
      <geom name="platform_joint2" type="sphere" pos="0.17601690618302054 -0.3827233907390007 0.0" size="0.0218823" />
      <geom name="platform_joint3" type="sphere" pos="0.41945663209400286 0.038926583119462205 0.0" size="0.0218823" />
      <geom name="platform_joint4" type="sphere" pos="0.2434397259109823 0.34379680761953835 0.0" size="0.0218823" />
      <geom name="platform_joint5" type="sphere" pos="-0.24343972591098212 0.34379680761953846 0.0" size="0.0218823" />
      <geom name="platform_joint6" type="sphere" pos="-0.4194566320940028 0.03892658311946249 0.0" size="0.0218823" />
    </body>
  </worldbody>
  <equality>
    <connect name="loop1" body1="rod1" body2="plate" anchor="0.0 0.0 0.910941" />
    <connect name="loop2" body1="rod2" body2="plate" anchor="0.0 0.0 0.910941" />
    <connect name="loop3" body1="rod3" body2="plate" anchor="0.0 0.0 0.910941" />
    <connect name="loop4" body1="rod4" body2="plate" anchor="0.0 0.0 0.910941" />
    <connect name="loop5" body1="rod5" body2="plate" anchor="0.0 0.0 0.910941" />
    <connect name="loop6" body1="rod6" body2="plate" anchor="0.0 0.0 0.910941" />
  </equality>
  <actuator>
    <motor name="servo1" joint="crank1" gear="1" ctrlrange="-8.4 8.4" />
    <motor name="servo2" joint="crank2" gear="1" ctrlrange="-8.4 8.4" />
    <motor name="servo3" joint="crank3" gear="1" ctrlrange="-8.4 8.4" />
    <motor name="servo4" joint="crank4" gear="1" ctrlrange="-8.4 8.4" />
    <motor name="servo5" joint="crank5" gear="1" ctrlrange="-8.4 8.4" />
    <motor name="servo6" joint="crank6" gear="1" ctrlrange="-8.4 8.4" />
  </actuator>
</mujoco>
