<?xml version="1.0" encoding="UTF-8"?>
<!-- Six platoon vehicles on the straight road, 10 m bumper-to-bumper at 7.5 m/s.
     Vehicle p_i's front bumper starts at 200 - i * (length + gap) = 200 - 15 i metres. -->
<routes>
    <vType id="platoon" vClass="passenger" length="5.0" minGap="2.0" width="1.8"
           accel="2.6" decel="4.5" emergencyDecel="8.0" apparentDecel="4.5"
           maxSpeed="36.0" sigma="0.0" tau="1.0" speedFactor="1.0" speedDev="0.0"
           carFollowModel="Krauss" emissionClass="HBEFA4/PC_petrol_Euro-6ab" color="0,120,255"/>
    <route id="main" edges="road"/>
    <vehicle id="p0" type="platoon" route="main" depart="0" departLane="0" departPos="200" departSpeed="7.5"/>
    <vehicle id="p1" type="platoon" route="main" depart="0" departLane="0" departPos="185" departSpeed="7.5"/>
    <vehicle id="p2" type="platoon" route="main" depart="0" departLane="0" departPos="170" departSpeed="7.5"/>
    <vehicle id="p3" type="platoon" route="main" depart="0" departLane="0" departPos="155" departSpeed="7.5"/>
    <vehicle id="p4" type="platoon" route="main" depart="0" departLane="0" departPos="140" departSpeed="7.5"/>
    <vehicle id="p5" type="platoon" route="main" depart="0" departLane="0" departPos="125" departSpeed="7.5"/>
</routes>
