<?xml version="1.0" encoding="UTF-8"?>
<!-- Mixed traffic: human drivers (SUMO's Krauss model) and connected vehicles of vType "cav"
     (safegap attach highway-mixed.sumocfg with vtype cav controls them).
     Every vType brakes at most at 6 m/s2 (emergencyDecel), the limit IDC's guard assumes of any
     predecessor, human or not. -->
<routes>
    <vType id="human" length="5" minGap="2.5" accel="2.0" decel="4.5" emergencyDecel="6"
           sigma="0.5" maxSpeed="36" speedFactor="normc(1,0.1,0.8,1.2)" color="0.7,0.7,0.7"/>
    <vType id="cav" length="5" minGap="2" accel="1.0" decel="2.0" emergencyDecel="6"
           sigma="0" maxSpeed="36" color="0,0.6,1"/>
    <route id="through" edges="e0 e1 e2"/>
    <flow id="humans" type="human" route="through" begin="0" end="3600" vehsPerHour="2400"
          departLane="random" departSpeed="desired"/>
    <flow id="cavs" type="cav" route="through" begin="0" end="3600" vehsPerHour="900"
          departLane="random" departSpeed="desired"/>
</routes>
