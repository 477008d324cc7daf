<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicle types and the route of the straight scenario. The platoon vehicles themselves are
     in platoon.rou.xml (for running the .sumocfg on its own); safegap's runner loads only this
     file and inserts the platoon itself, with the vType of the chosen controller. -->
<routes>
    <vType id="platoon" vClass="passenger" length="5.0" minGap="2.0" width="1.8"
           accel="2.6" decel="4.5" emergencyDecel="8.0" apparentDecel="4.5"
           maxSpeed="36.0" sigma="0.0" tau="1.0" speedFactor="1.0" speedDev="0.0"
           carFollowModel="Krauss" emissionClass="HBEFA4/PC_petrol_Euro-6ab" color="0,120,255"/>
    <!-- SUMO's own peers, selected by the runner with vehicle.setType: no project code decides
         their speeds. CACC: SUMO's cooperative ACC model; CC with PLOEG: the Plexe controller. -->
    <vType id="platoon_cacc" vClass="passenger" length="5.0" minGap="2.0" width="1.8"
           accel="2.6" decel="4.5" emergencyDecel="8.0" maxSpeed="36.0" sigma="0.0" tau="0.6"
           speedFactor="1.0" speedDev="0.0" carFollowModel="CACC" speedControlGainCACC="-0.4"
           gapClosingControlGainGap="0.005" gapClosingControlGainGapDot="0.05"
           gapControlGainGap="0.45" gapControlGainGapDot="0.0125" collisionAvoidanceGainGap="0.45"
           collisionAvoidanceGainGapDot="0.05" tauCACCToACC="1.1"
           emissionClass="HBEFA4/PC_petrol_Euro-6ab" color="0,200,80"/>
    <vType id="platoon_ploeg" vClass="passenger" length="5.0" minGap="0.0" width="1.8"
           accel="2.6" decel="8.0" emergencyDecel="8.0" maxSpeed="36.0" sigma="0.0"
           speedFactor="1.0" speedDev="0.0" carFollowModel="CC" tauEngine="0.5" omegaN="0.2"
           xi="1" c1="0.5" lanesCount="1" ccAccel="2.6" ploegKp="0.2" ploegKd="0.7" ploegH="0.5"
           emissionClass="HBEFA4/PC_petrol_Euro-6ab" color="200,80,0"/>
    <route id="main" edges="road"/>
</routes>
