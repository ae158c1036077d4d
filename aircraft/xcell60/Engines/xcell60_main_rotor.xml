<?xml version="1.0"?>
<!-- X-Cell 60SE main rotor (FGRotor). Values in JSBSim units; SI values and
     sources are in ../README.md. Cyclic inputs of FGRotor are left at zero:
     the tip-path-plane tilt is the FCS flapping state (see xcell60.xml). -->
<rotor name="xcell60_main_rotor">
  <diameter unit="FT">           5.0853 </diameter>      <!-- R = 0.775 m -->
  <numblades>                         2 </numblades>
  <gearratio>                       1.0 </gearratio>     <!-- rotor rpm = dictated rpm -->
  <nominalrpm>                   1594.7 </nominalrpm>    <!-- 167 rad/s -->
  <chord unit="FT">             0.19685 </chord>         <!-- 0.060 m -->
  <liftcurveslope>                  6.0 </liftcurveslope> <!-- 1/rad -->
  <twist unit="RAD">                0.0 </twist>         <!-- untwisted blades -->
  <flappingmoment unit="SLUG*FT2">0.0280 </flappingmoment> <!-- 0.038 kg m^2, estimate -->
  <massmoment>                    0.010 </massmoment>    <!-- slug ft; unused with zero hinge offset -->
  <polarmoment unit="SLUG*FT2">   0.062 </polarmoment>   <!-- unused with dictated rpm -->
  <tiplossfactor>                   1.0 </tiplossfactor>
  <inflowlag>                     0.02307 </inflowlag>      <!-- s, FGRotor estimate 16/(Lock number x Omega) -->
  <hingeoffset unit="FT">           0.0 </hingeoffset>   <!-- hub moment comes from the FCS flapping state -->
  <groundeffectexp>                 0.0 </groundeffectexp>
  <ExternalRPM>                      -1 </ExternalRPM>   <!-- rpm from propulsion/engine[0]/x-rpm-dict -->
</rotor>
