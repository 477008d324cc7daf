<?xml version="1.0" encoding="UTF-8"?>
<!-- Six platoon vehicles on the straight road, 10 m bumper-to-bumper at 7.5 m/s.
     Vehicle p_i's front bumper starts at 200 - i * (length + gap) = 200 - 15 i metres.
     The types and the route are in straight.rou.xml, which must be loaded first. -->
<routes>
    <vehicle id="p0" type="platoon" route="main" depart="0" departLane="0" departPos="200" departSpeed="7.5"/>
    <vehicle id="p1" type="platoon" route="main" depart="0" departLane="0" departPos="185" departSpeed="7.5"/>
    <vehicle id="p2" type="platoon" route="main" depart="0" departLane="0" departPos="170" departSpeed="7.5"/>
    <vehicle id="p3" type="platoon" route="main" depart="0" departLane="0" departPos="155" departSpeed="7.5"/>
    <vehicle id="p4" type="platoon" route="main" depart="0" departLane="0" departPos="140" departSpeed="7.5"/>
    <vehicle id="p5" type="platoon" route="main" depart="0" departLane="0" departPos="125" departSpeed="7.5"/>
</routes>
