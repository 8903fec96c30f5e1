# joint limits of arm3.urdf.xacro, in degrees (xacro's !degrees: radians on load)
joint1: {lower: !degrees -170, upper: !degrees 170}
joint2: {lower: !degrees -120, upper: !degrees 120}
