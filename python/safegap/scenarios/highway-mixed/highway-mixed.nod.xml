<?xml version="1.0" encoding="UTF-8"?>
<!-- A 3 km three-lane highway in three edges; regenerate the network with
     netconvert, nod and edg files in, net out, no turnarounds -->
<nodes>
    <node id="west" x="0" y="0"/>
    <node id="a" x="1000" y="0"/>
    <node id="b" x="2000" y="0"/>
    <node id="east" x="3000" y="0"/>
</nodes>
