<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicle types of the merge scenario. Humans: SUMO's Krauss model at its defaults (accel
     2.6, decel 4.5, sigma 0.5, tau 1 s), except emergencyDecel 6 m/s2, the most any predecessor
     brakes in the safety guards of safegap's controllers. The connected vehicles ("cav") are
     driven by safegap's PlatoonControl, which gives the controllers this vType's accel (2.6
     m/s2, the acceleration of every vType here) instead of their 1 m/s2 comfort default, and
     IDC its decel as the band's deceleration (4.5 m/s2, every vType's; instead of 2 m/s2;
     safegap.bottleneck.controller_params), and keeps their commands to SUMO's allowed speed (the lane's
     limit times the speed factor, as every SUMO driver); SUMO's own peers are "cav_cacc" (carFollowModel CACC,
     time gap 0.6 s) and "cav_acc" (carFollowModel ACC, time gap 1.1 s), both with the gains of
     SUMO's defaults (Milanes & Shladover 2014; Xiao, Wang & van Arem 2017). Every vType brakes
     at most at 6 m/s2 (one physical limit for all). SUMO's ACC accepts a lane change in front of
     an ACC follower at its equilibrium spacing (MSCFModel_ACC::getSecureGap), not at a braking
     distance; at 6 m/s2 that gave its few contacts in the quick sweep (none at SUMO's default 9,
     docs/experiments.md). -->
<routes>
    <vType id="human" vClass="passenger" length="5" minGap="2.5" emergencyDecel="6"
           color="0.7,0.7,0.7"/>
    <!-- tau matters for a cav only while SUMO drives it: insertion, no leader within the
         plugin's sensor range, the lane-change safety checks of its new follower. Inserted at
         tau 0.25 s (SUMO inserts a vehicle only at its own safe gap: at 0.6 s and 33 m/s that
         capped the supply at about 4,500 veh/h/lane, below what IDC on 6G keeps), then the
         bottleneck run sets the CACC peer's 0.6 s on each cav as it departs
         (safegap.bottleneck.CAV_TAU_S) for the rest. -->
    <vType id="cav" vClass="passenger" length="5" minGap="2" accel="2.6" decel="4.5"
           emergencyDecel="6" sigma="0" tau="0.25" color="0,0.6,1"/>
    <vType id="cav_cacc" vClass="passenger" length="5" minGap="2" accel="2.6" decel="4.5"
           emergencyDecel="6" sigma="0" tau="0.6" carFollowModel="CACC" tauCACCToACC="1.1"
           color="0,0.8,0.3"/>
    <vType id="cav_acc" vClass="passenger" length="5" minGap="2" accel="2.6" decel="4.5"
           emergencyDecel="6" sigma="0" tau="1.1" carFollowModel="ACC" color="0.9,0.5,0"/>
</routes>
