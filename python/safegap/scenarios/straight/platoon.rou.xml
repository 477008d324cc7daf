<?xml version="1.0" encoding="UTF-8"?>
<!-- Six platoon vehicles on the straight road, 6.5 m bumper-to-bumper at 7.5 m/s (the gap of
     scenario.toml, inside IDC's band under the load-aware bound).
     Vehicle p_i's front bumper starts at 200 - i * (length + gap) = 200 - 11.5 i metres.
     SUMO's insertion checks are off, as in the runner's own route file: the gap is below a
     Krauss driver's safe insertion gap at this speed, and is set on purpose.
     The types and the route are in straight.rou.xml, which must be loaded first. -->
<routes>
    <vehicle id="p0" type="platoon" route="main" depart="0" departLane="0" departPos="200" departSpeed="7.5" insertionChecks="none"/>
    <vehicle id="p1" type="platoon" route="main" depart="0" departLane="0" departPos="188.5" departSpeed="7.5" insertionChecks="none"/>
    <vehicle id="p2" type="platoon" route="main" depart="0" departLane="0" departPos="177" departSpeed="7.5" insertionChecks="none"/>
    <vehicle id="p3" type="platoon" route="main" depart="0" departLane="0" departPos="165.5" departSpeed="7.5" insertionChecks="none"/>
    <vehicle id="p4" type="platoon" route="main" depart="0" departLane="0" departPos="154" departSpeed="7.5" insertionChecks="none"/>
    <vehicle id="p5" type="platoon" route="main" depart="0" departLane="0" departPos="142.5" departSpeed="7.5" insertionChecks="none"/>
</routes>
