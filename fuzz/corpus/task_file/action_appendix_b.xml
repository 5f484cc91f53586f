<Action name="Template" objectID="1" id="123" taskID="123"
priority="0.345" location="0.5, 0.3, 0.4" sigma="0.1, 0.2, 0.8"
lambda="0.08" time="123.4, 40.5" description="Does nothing"
version="0.1">

  <ELstart>
    <ADD taskID="" actionID="" EL_ID="1" comment= "IDs will get actions
IDs, 0s will be independent">
      <ELheader threshold="0.9" objectID="" exeFilename="test_EL.py"
description="randomly cause an event">
        <RESPONSE command="addAction"
filename="Sleep.xml" pool="PS" actionID="999"/>
      </ELheader>
    </ADD>
  </ELstart>
  <ELfinal>
    <ADD taskID="0" actionID="0" EL_ID="2" filename="ELtest.xml"/>
    <RM taskID="" actionID="" EL_ID="1"/>
  </ELfinal>
  <Plan>
    <Parameter type="String" value="Plan param" name="var_Name1"
description="Pseudo variable for plan"/>
    <Parameter type="Integer" value="1" name="var_Name2"
description="Pseudo variable for plan"/>
    <ReturnValue type="Unknown" value="" name="RETURNVALUE0"
description=""/>
    <Block uiBlockType="Action" uiPosX="0" uiPosY="0" InitText=""
ExeText="" EndText="" ErrorText=""/>

    <SingleTask name="STARTSTATE" category="FlowControl" id="0"
priority="" description="">
      <Block uiBlockType="Start" uiPosX="-346" uiPosY="-861" InitText=""
ExeText="" EndText="" ErrorText=""/>
    </SingleTask>

    <SingleTask name="PS_uTaskTemplate" category="PS" id="1"
priority="NORMAL" description="Template to help writing micro tasks">
      <Parameter type="String" value="var_Name1" name="varName1"
description="Pseudo variable 1"/>
<Parameter type="Integer" value="12" name="varName2"
description="Pseudo variable 2"/>
<Parameter type="Double" value="1.2" name="varName3"
description="Pseudo variable 3"/>
<ReturnValue type="Integer" value="var_Name2" name="retName1"
description="return value from micro task"/>
<Block uiBlockType="MicroTask" uiPosX="-346" uiPosY="-911"
InitText="" ExeText="" EndText="" ErrorText=""/>
</SingleTask>

<SingleTask name="PS_uTaskSleep" category="PS" id="2" priority="NORMAL"
description="non busy Sleep/wait for given time, good for cooling down CPU">
  <Parameter type="Float" value="5.0" name="sleepTime"
description="time to sleep [s]"/>
  <Block uiBlockType="MicroTask" uiPosX="-346" uiPosY="-951" InitText=""
ExeText="" EndText="" ErrorText=""/>
</SingleTask>

<SingleTask name="IF" category="FlowControl" id="4" priority="Normal"
description="STARTING IF">
  <Parameter type="Integer" value="var_Name2" name="IFINPUT"
description=""/>
  <Block uiBlockType="If" uiPosX="-164" uiPosY="251" InitText=""
ExeText="" EndText="" ErrorText=""/>
</SingleTask>

<SingleTask name="FINALSTATE" category="FlowControl" id="5"
priority="" description="">
  <Block uiBlockType="Final" uiPosX="-346" uiPosY="-861" InitText=""
ExeText="" EndText="" ErrorText=""/>
</SingleTask>

<Connections>
  <Connect From="0" FromPos="3" To="1" ToPos="1"/>
  <Connect From="1" FromPos="3" To="2" ToPos="1"/>
  <Connect From="2" FromPos="3" To="4" ToPos="1"/>
  <Connect From="4" FromPos="2" To="5" ToPos="1"/>
  <Connect From="4" FromPos="3" To="2" ToPos="2"/>
</Connections>
</Plan>
</Action>
