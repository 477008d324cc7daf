<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T11:17:08.916386+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="highway-mixed.nod.xml"/>
        <edge-files value="highway-mixed.edg.xml"/>
    </input>

    <output>
        <output-file value="highway-mixed.net.xml"/>
    </output>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,3000.00,0.00" origBoundary="0.00,0.00,3000.00,0.00" projParameter="!"/>

    <edge id=":a_0" function="internal">
        <lane id=":a_0_0" index="0" speed="33.33" length="0.10" shape="1000.00,-8.00 1000.00,-8.00"/>
        <lane id=":a_0_1" index="1" speed="33.33" length="0.10" shape="1000.00,-4.80 1000.00,-4.80"/>
        <lane id=":a_0_2" index="2" speed="33.33" length="0.10" shape="1000.00,-1.60 1000.00,-1.60"/>
    </edge>
    <edge id=":b_0" function="internal">
        <lane id=":b_0_0" index="0" speed="33.33" length="0.10" shape="2000.00,-8.00 2000.00,-8.00"/>
        <lane id=":b_0_1" index="1" speed="33.33" length="0.10" shape="2000.00,-4.80 2000.00,-4.80"/>
        <lane id=":b_0_2" index="2" speed="33.33" length="0.10" shape="2000.00,-1.60 2000.00,-1.60"/>
    </edge>

    <edge id="e0" from="west" to="a" priority="-1">
        <lane id="e0_0" index="0" speed="33.33" length="1000.00" shape="0.00,-8.00 1000.00,-8.00"/>
        <lane id="e0_1" index="1" speed="33.33" length="1000.00" shape="0.00,-4.80 1000.00,-4.80"/>
        <lane id="e0_2" index="2" speed="33.33" length="1000.00" shape="0.00,-1.60 1000.00,-1.60"/>
    </edge>
    <edge id="e1" from="a" to="b" priority="-1">
        <lane id="e1_0" index="0" speed="33.33" length="1000.00" shape="1000.00,-8.00 2000.00,-8.00"/>
        <lane id="e1_1" index="1" speed="33.33" length="1000.00" shape="1000.00,-4.80 2000.00,-4.80"/>
        <lane id="e1_2" index="2" speed="33.33" length="1000.00" shape="1000.00,-1.60 2000.00,-1.60"/>
    </edge>
    <edge id="e2" from="b" to="east" priority="-1">
        <lane id="e2_0" index="0" speed="33.33" length="1000.00" shape="2000.00,-8.00 3000.00,-8.00"/>
        <lane id="e2_1" index="1" speed="33.33" length="1000.00" shape="2000.00,-4.80 3000.00,-4.80"/>
        <lane id="e2_2" index="2" speed="33.33" length="1000.00" shape="2000.00,-1.60 3000.00,-1.60"/>
    </edge>

    <junction id="a" type="priority" x="1000.00" y="0.00" incLanes="e0_0 e0_1 e0_2" intLanes=":a_0_0 :a_0_1 :a_0_2" shape="1000.00,0.00 1000.00,-9.60 1000.00,0.00">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="b" type="priority" x="2000.00" y="0.00" incLanes="e1_0 e1_1 e1_2" intLanes=":b_0_0 :b_0_1 :b_0_2" shape="2000.00,0.00 2000.00,-9.60 2000.00,0.00">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="east" type="dead_end" x="3000.00" y="0.00" incLanes="e2_0 e2_1 e2_2" intLanes="" shape="3000.00,-9.60 3000.00,0.00"/>
    <junction id="west" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-9.60"/>

    <connection from="e0" to="e1" fromLane="0" toLane="0" via=":a_0_0" dir="s" state="M"/>
    <connection from="e0" to="e1" fromLane="1" toLane="1" via=":a_0_1" dir="s" state="M"/>
    <connection from="e0" to="e1" fromLane="2" toLane="2" via=":a_0_2" dir="s" state="M"/>
    <connection from="e1" to="e2" fromLane="0" toLane="0" via=":b_0_0" dir="s" state="M"/>
    <connection from="e1" to="e2" fromLane="1" toLane="1" via=":b_0_1" dir="s" state="M"/>
    <connection from="e1" to="e2" fromLane="2" toLane="2" via=":b_0_2" dir="s" state="M"/>

    <connection from=":a_0" to="e1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":a_0" to="e1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":a_0" to="e1" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":b_0" to="e2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":b_0" to="e2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":b_0" to="e2" fromLane="2" toLane="2" dir="s" state="M"/>

</net>
