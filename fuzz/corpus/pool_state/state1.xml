<ActionPool format="1" resource="base" nextTask="2" nextAction="4" nextRun="1" paused="0" robotPaused="0" tAve="5" tAveRuns="0" rng="1" selections="6">
  <Stat file="LookTogether.xml" mean="3" variance="1" runs="0" chosen="1"/>
  <Stat file="LookWhileFree.xml" mean="3" variance="1" runs="0" chosen="1"/>
  <Stat file="LookSometime.xml" mean="0" variance="0" runs="0" chosen="1"/>
  <Seen sender="apctl-6234" id="3049095673198235161"/>
  <Seen sender="pool/ptu" id="5943004971931794553"/>
  <Seen sender="pool/ptu" id="5943004971931794555"/>
  <Seen sender="pool/ptu" id="5943004971931794556"/>
  <Seen sender="pool/ptu" id="5943004971931794558"/>
  <Ended task="1" outcome="completed" failed="0"/>
</ActionPool>
