<?xml version="1.0"?>
<!-- X-Cell 60SE tail rotor (FGRotor, TAIL control map: only
     propulsion/engine[1]/antitorque-ctrl-rad). Driven from the main rotor:
     rpm = engine 0 rpm / gearratio, so gearratio = 1/4.66. -->
<rotor name="xcell60_tail_rotor">
  <diameter unit="FT">           0.8530 </diameter>      <!-- R = 0.13 m -->
  <numblades>                         2 </numblades>
  <gearratio>                  0.214592 </gearratio>     <!-- 1/4.66 -->
  <nominalrpm>                   7431.5 </nominalrpm>    <!-- 4.66 x 167 rad/s -->
  <chord unit="FT">              0.0951 </chord>         <!-- 0.029 m, estimate -->
  <liftcurveslope>                  5.0 </liftcurveslope> <!-- 1/rad, estimate -->
  <twist unit="RAD">                0.0 </twist>
  <flappingmoment unit="SLUG*FT2">6.2e-5 </flappingmoment> <!-- estimate -->
  <massmoment>                   0.0005 </massmoment>
  <polarmoment unit="SLUG*FT2">  0.0002 </polarmoment>
  <tiplossfactor>                   1.0 </tiplossfactor>
  <inflowlag>                     0.03439 </inflowlag>      <!-- s, FGRotor estimate 16/(Lock number x Omega) -->
  <hingeoffset unit="FT">           0.0 </hingeoffset>
  <groundeffectexp>                 0.0 </groundeffectexp>
  <ExternalRPM>                       0 </ExternalRPM>   <!-- driven by engine 0 -->
  <controlmap>                     TAIL </controlmap>
</rotor>
